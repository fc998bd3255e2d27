# Tests of model/full (the Monte Carlo paint models) and the accuracy sweep / benchmark programs.
nacre_add_test(full_monte_carlo_test SOURCES monte_carlo_test.cpp test_paints.cpp LIBS nacre_full LABELS full)
nacre_add_test(full_flake_field_test SOURCES flake_field_test.cpp LIBS nacre_full LABELS full)
