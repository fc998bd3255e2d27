nacre_add_test(core_test SOURCES status_test.cpp geometry_test.cpp csv_test.cpp aperture_test.cpp brdf_cache_test.cpp LIBS nacre_core)
