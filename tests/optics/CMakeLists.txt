# Tests of model/optics and of the `nacre thin-film` command.
nacre_add_test(optics_fresnel_test SOURCES fresnel_test.cpp LIBS nacre_optics LABELS optics)
nacre_add_test(optics_thin_film_test SOURCES thin_film_test.cpp LIBS nacre_optics LABELS optics)
nacre_add_test(optics_materials_test SOURCES materials_test.cpp LIBS nacre_optics LABELS optics)

# The command, run as a user runs it.
nacre_add_test(optics_thin_film_cli_test SOURCES thin_film_cli_test.cpp LIBS nacre_optics LABELS optics cli)
target_compile_definitions(optics_thin_film_cli_test PRIVATE NACRE_TOOL="$<TARGET_FILE:nacre>")
add_dependencies(optics_thin_film_cli_test nacre)

# The seed corpus is copied into the build tree, since libFuzzer adds the inputs it finds to that folder.
if(NACRE_FUZZ)
  file(COPY ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_corpus DESTINATION ${CMAKE_CURRENT_BINARY_DIR})
endif()
nacre_add_fuzzer(optics_stack_parse_fuzzer SOURCES stack_parse_fuzzer.cpp LIBS nacre_optics SECONDS 5
                 CORPUS ${CMAKE_CURRENT_BINARY_DIR}/fuzz_corpus)

nacre_add_bench(optics_bench SOURCES optics_bench.cpp LIBS nacre_optics)
