# Tests of the fast paint model (model/fast).
nacre_add_test(fast_slab_test SOURCES slab_test.cpp LIBS nacre_fast)
nacre_add_test(fast_model_test SOURCES fast_model_test.cpp LIBS nacre_fast)
nacre_add_test(fast_polar_nodes_test SOURCES polar_nodes_test.cpp LIBS nacre_fast)
nacre_add_test(fast_stress_test SOURCES stress_test.cpp LIBS nacre_fast TIMEOUT 600)
nacre_add_bench(bench_fast SOURCES bench_fast.cpp LIBS nacre_fast nacre_paint)
nacre_add_bench(bench_dense SOURCES bench_dense.cpp LIBS nacre_fast)
nacre_add_bench(bench_directions SOURCES bench_directions.cpp LIBS nacre_fast nacre_paint)
# Against Prahl's ad when given the path of a libiad.so built from its public source (docs/benchmarks/fast.md).
nacre_add_bench(bench_slab SOURCES bench_slab.cpp LIBS nacre_fast ${CMAKE_DL_LIBS})
nacre_add_test(fast_eigen_slab_test SOURCES eigen_slab_test.cpp LIBS nacre_fast nacre_paint)
# The accuracy sweep's paint is shared with the fast-vs-full comparisons (tests/full/fast_comparison.h).
nacre_add_test(fast_shadow_hiding_test SOURCES shadow_hiding_test.cpp ../full/fast_comparison.cpp LIBS nacre_fast nacre_paint)
