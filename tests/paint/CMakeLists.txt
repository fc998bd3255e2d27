# Tests of the paint composition (model/paint) and of the commands built on it.
nacre_add_test(paint_parse_test SOURCES paint_parse_test.cpp LIBS nacre_paint nlohmann_json::nlohmann_json)
nacre_add_test(flake_optics_test SOURCES flake_optics_test.cpp LIBS nacre_paint)
