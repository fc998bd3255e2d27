# Tests of the paint composition (model/paint) and of the commands built on it.
nacre_add_test(paint_parse_test SOURCES paint_parse_test.cpp LIBS nacre_paint nlohmann_json::nlohmann_json)
nacre_add_test(flake_optics_test SOURCES flake_optics_test.cpp LIBS nacre_paint)
nacre_add_test(formulation_test SOURCES formulation_test.cpp LIBS nacre_paint nlohmann_json::nlohmann_json)
nacre_add_test(flake_colors_test SOURCES flake_colors_test.cpp LIBS nacre_paint)

# Command-line tests: exit status and the one-line message, with the tool built here.
function(paint_cli_test name rc)
  cmake_parse_arguments(ARG "" "STDOUT;STDERR;STDERR_LINES" "ARGS" ${ARGN})
  set(defs -DEXPECT_RC=${rc})
  if(DEFINED ARG_STDOUT)
    list(APPEND defs "-DEXPECT_STDOUT=${ARG_STDOUT}")
  endif()
  if(DEFINED ARG_STDERR)
    list(APPEND defs "-DEXPECT_STDERR=${ARG_STDERR}")
  endif()
  if(DEFINED ARG_STDERR_LINES)
    list(APPEND defs "-DEXPECT_STDERR_LINES=${ARG_STDERR_LINES}")
  endif()
  # The command travels as one -D value: its arguments are joined with '|' (run_cli.cmake splits them),
  # since an escaped ';' would not split again inside the script.
  string(REPLACE ";" "|" cmd "$<TARGET_FILE:nacre>;${ARG_ARGS}")
  add_test(NAME paint_cli_${name}
           COMMAND ${CMAKE_COMMAND} "-DCMD=${cmd}" ${defs} -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli.cmake)
  set_tests_properties(paint_cli_${name} PROPERTIES LABELS cli TIMEOUT 60)
endfunction()

set(paints ${CMAKE_SOURCE_DIR}/data/paints)
set(bad ${CMAKE_CURRENT_SOURCE_DIR}/bad)
paint_cli_test(validate_ok 0 ARGS validate ${paints}/white_pearl.json ${paints}/solid_blue.json
               STDOUT "white_pearl.json: ok \\(\"white pearl\", 3 layers, 1 pigment, 1 flake, lambertian substrate\\)")
paint_cli_test(validate_range 2 ARGS validate ${bad}/pvc_too_high.json
               # '.' for the interval's '[': an unbalanced '[' would stop CMake splitting the arguments after it.
               STDERR "^nacre: [^\n]*pvc_too_high.json: layers\\[1\\].flakes\\[0\\].pvc: 1.7 is outside .0, 1\\)\n$"
               STDERR_LINES 1)
paint_cli_test(validate_syntax 2 ARGS validate ${bad}/syntax.json
               STDERR "syntax.json: line 4, column 10: JSON syntax error" STDERR_LINES 1)
paint_cli_test(validate_missing_file 2 ARGS validate ${bad}/no_such_file.json
               STDERR "no_such_file.json: cannot open the file" STDERR_LINES 1)
paint_cli_test(validate_one_line_per_bad_file 2 ARGS validate ${bad}/syntax.json ${paints}/solid_blue.json ${bad}/pvc_too_high.json
               STDOUT "solid_blue.json: ok" STDERR_LINES 2)
paint_cli_test(formulation_text 0 ARGS formulation ${paints}/silver_metallic.json --solids-fraction 0.25
               STDOUT "layer 2 \"basecoat\": dry 15 um, wet 60 um")
paint_cli_test(formulation_json 0 ARGS formulation ${paints}/solid_blue.json --json
               STDOUT "\"solids_fraction\": 0.5")
paint_cli_test(formulation_bad_solids 2 ARGS formulation ${paints}/solid_blue.json --solids-fraction 1.5
               STDERR "solids-fraction" STDERR_LINES 1)
paint_cli_test(formulation_bad_paint 2 ARGS formulation ${bad}/pvc_too_high.json
               STDERR "layers\\[1\\].flakes\\[0\\].pvc: 1.7 is outside" STDERR_LINES 1)
paint_cli_test(flake_colors 0 ARGS flake-colors ${paints}/red_pearl_over_black.json --illuminant D50 --observer 2
               STDOUT "red interference pearl")
paint_cli_test(flake_colors_bad_illuminant 2 ARGS flake-colors ${paints}/red_pearl_over_black.json --illuminant F11
               STDERR "F11" STDERR_LINES 1)

# The parser's fuzz target (built with -DNACRE_FUZZ=ON, clang); CTest runs it for a few seconds from a
# copy of the example paints (libFuzzer writes new inputs into its corpus folder, so not data/ itself).
set(paint_corpus ${CMAKE_CURRENT_BINARY_DIR}/paint_fuzzer_corpus)
file(MAKE_DIRECTORY ${paint_corpus})
file(GLOB paint_seeds ${CMAKE_SOURCE_DIR}/data/paints/*.json ${CMAKE_CURRENT_SOURCE_DIR}/bad/*.json)
file(COPY ${paint_seeds} DESTINATION ${paint_corpus})
nacre_add_fuzzer(paint_fuzzer SOURCES ${CMAKE_SOURCE_DIR}/tests/fuzz/paint_fuzzer.cpp LIBS nacre_paint
                 SECONDS 5 CORPUS ${paint_corpus})

nacre_add_bench(bench_paint SOURCES bench_paint.cpp LIBS nacre_paint)
