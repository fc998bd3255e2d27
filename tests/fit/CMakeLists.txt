# Tests of model/fit: parameter paths and bounds, the samples format, derivatives, bounds, robust loss,
# multi-start, covariance and recovery of known compositions from synthetic data.
nacre_add_test(fit_parameters_test SOURCES parameters_test.cpp LIBS nacre_fit)
nacre_add_test(fit_samples_test SOURCES samples_test.cpp LIBS nacre_fit)
nacre_add_test(fit_fitter_test SOURCES fitter_test.cpp LIBS nacre_fit)
# The fit with the real fast model (small grid, few nodes: seconds).
nacre_add_test(fit_fast_model_test SOURCES fast_model_fit_test.cpp LIBS nacre_fit nacre_fast)
nacre_add_bench(fit_bench SOURCES fit_bench.cpp LIBS nacre_fit nacre_fast nlohmann_json::nlohmann_json)
add_test(NAME fit_cli_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:nacre> ${NACRE_SOURCE_DATA_DIR})
set_tests_properties(fit_cli_test PROPERTIES TIMEOUT 300)
if(NOT NACRE_SANITIZE)
  # The on-line refit during `nacre scan` against `nacre sim` (a separate process, Unix socket). Not in
  # the sanitizer build: there the instrumented simulator cannot answer the rig protocol's 200 ms request
  # deadline while it renders a geometry, so every geometry fails before the fit is reached.
  add_test(NAME fit_scan_cli_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scan_fit_cli_test.sh $<TARGET_FILE:nacre> ${NACRE_SOURCE_DATA_DIR})
  set_tests_properties(fit_scan_cli_test PROPERTIES TIMEOUT 300)
endif()
# Fuzz target of the CSV readers: the numeric table and the samples file (clang, NACRE_FUZZ).
set(csv_corpus ${CMAKE_CURRENT_BINARY_DIR}/csv_fuzzer_corpus)
file(MAKE_DIRECTORY ${csv_corpus})
file(GLOB csv_seeds ${CMAKE_CURRENT_SOURCE_DIR}/csv_fuzz_seeds/*.csv)
file(COPY ${csv_seeds} DESTINATION ${csv_corpus})
nacre_add_fuzzer(csv_fuzzer SOURCES ${CMAKE_SOURCE_DIR}/tests/fuzz/csv_fuzzer.cpp LIBS nacre_fit nacre_core
                 SECONDS 5 CORPUS ${csv_corpus})
