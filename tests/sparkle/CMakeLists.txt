# Tests of model/sparkle: the flake field against its own expectation and the fast model, the texture
# camera's figures and their trends.
nacre_add_test(sparkle_test SOURCES sparkle_test.cpp LIBS nacre_sparkle nacre_fast nacre_paint)
add_test(NAME sparkle_cli_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sparkle_cli_test.sh $<TARGET_FILE:nacre> ${NACRE_SOURCE_DATA_DIR})
set_tests_properties(sparkle_cli_test PROPERTIES TIMEOUT 300)
nacre_add_bench(bench_sparkle SOURCES bench_sparkle.cpp LIBS nacre_sparkle nacre_fast nacre_paint)
