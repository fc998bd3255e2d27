# Tests of model/full (the Monte Carlo paint models) and the accuracy sweep / benchmark programs.
nacre_add_test(full_monte_carlo_test SOURCES monte_carlo_test.cpp test_paints.cpp LIBS nacre_full LABELS full)
nacre_add_test(full_flake_field_test SOURCES flake_field_test.cpp LIBS nacre_full LABELS full)
nacre_add_test(full_fast_agreement_test SOURCES fast_agreement_test.cpp test_paints.cpp fast_comparison.cpp
               LIBS nacre_full nacre_fast LABELS full TIMEOUT 600 SHARDS 3)
nacre_add_bench(full_accuracy_sweep SOURCES accuracy_sweep.cpp fast_comparison.cpp LIBS nacre_full nacre_fast)
nacre_add_bench(full_placement_compare SOURCES placement_compare.cpp fast_comparison.cpp LIBS nacre_full nacre_fast)
nacre_add_bench(full_bench SOURCES bench_full.cpp LIBS nacre_full)
