nacre_add_test(scan_test SOURCES plan_test.cpp sample_store_test.cpp LIBS nacre_scan)
nacre_add_test(scanner_test SOURCES scanner_test.cpp LIBS nacre_scan nacre_sim nacre_spectra TIMEOUT 600)
nacre_add_bench(bench_scan SOURCES bench_scan.cpp LIBS nacre_scan)
# Fuzz target of the plan parser (clang, NACRE_FUZZ), seeded with the demo's plan.
set(plan_corpus ${CMAKE_CURRENT_BINARY_DIR}/plan_fuzzer_corpus)
file(MAKE_DIRECTORY ${plan_corpus})
file(COPY ${CMAKE_SOURCE_DIR}/data/demo/inplane45.json DESTINATION ${plan_corpus})
nacre_add_fuzzer(plan_fuzzer SOURCES ${CMAKE_SOURCE_DIR}/tests/fuzz/plan_fuzzer.cpp LIBS nacre_scan
                 SECONDS 5 CORPUS ${plan_corpus})
# A short soak through the command line (tests/scan/soak.py; the 10,000-sample run is in
# docs/benchmarks/rig.md): every geometry stored once or failed with the rig's reason, no outlier value,
# memory flat, under 1e-3 corrupted bytes, 1 % dropped frames and a disconnect every 50 samples. Not in the
# sanitizer pass, as the other command-line tests (and its quarantine grows memory by design); the
# in-process fault tests run there.
if(NOT NACRE_SANITIZE)
  add_test(NAME scan_soak_cli_test
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/soak.py --nacre $<TARGET_FILE:nacre> --samples 200
                   --disconnect-every 50 --timeout-s 600)
  set_tests_properties(scan_soak_cli_test PROPERTIES TIMEOUT 900 LABELS cli)
endif()
