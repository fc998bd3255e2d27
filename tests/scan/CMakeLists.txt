nacre_add_test(scan_test SOURCES plan_test.cpp sample_store_test.cpp LIBS nacre_scan)
nacre_add_test(scanner_test SOURCES scanner_test.cpp LIBS nacre_scan nacre_sim TIMEOUT 600)
nacre_add_bench(bench_scan SOURCES bench_scan.cpp LIBS nacre_scan)
