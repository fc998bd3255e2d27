# Tests of model/spectra (colorimetry, colour spaces, colour differences) and of the colour commands.
nacre_add_test(spectra_colorimetry_test SOURCES colorimetry_test.cpp LIBS nacre_spectra LABELS spectra)
nacre_add_test(spectra_bands_test SOURCES bands_test.cpp LIBS nacre_spectra LABELS spectra)
nacre_add_test(spectra_color_difference_test SOURCES color_difference_test.cpp LIBS nacre_spectra
               LABELS spectra)
# Runs the built `nacre` binary (its path through $<TARGET_FILE:nacre>).
nacre_add_test(spectra_color_cli_test SOURCES color_cli_test.cpp LIBS nacre_spectra LABELS spectra cli)
target_compile_definitions(spectra_color_cli_test PRIVATE NACRE_BIN="$<TARGET_FILE:nacre>")
add_dependencies(spectra_color_cli_test nacre)
nacre_add_bench(spectra_bench SOURCES spectra_bench.cpp LIBS nacre_spectra)
