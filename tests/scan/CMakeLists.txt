nacre_add_test(scan_test SOURCES plan_test.cpp sample_store_test.cpp LIBS nacre_scan)
nacre_add_test(scanner_test SOURCES scanner_test.cpp LIBS nacre_scan nacre_sim TIMEOUT 600)
nacre_add_bench(bench_scan SOURCES bench_scan.cpp LIBS nacre_scan)
# Fuzz target of the plan parser (clang, NACRE_FUZZ), seeded with the demo's plan.
set(plan_corpus ${CMAKE_CURRENT_BINARY_DIR}/plan_fuzzer_corpus)
file(MAKE_DIRECTORY ${plan_corpus})
file(COPY ${CMAKE_SOURCE_DIR}/data/demo/inplane45.json DESTINATION ${plan_corpus})
nacre_add_fuzzer(plan_fuzzer SOURCES ${CMAKE_SOURCE_DIR}/tests/fuzz/plan_fuzzer.cpp LIBS nacre_scan
                 SECONDS 5 CORPUS ${plan_corpus})
