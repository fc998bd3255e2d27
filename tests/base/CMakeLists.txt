# Tests of base/: Status and StatusOr, directions and the ASTM geometries, the CSV reader.
nacre_add_test(base_test SOURCES status_test.cpp geometry_test.cpp csv_test.cpp LIBS nacre_base)
