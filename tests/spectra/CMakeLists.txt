# Tests of model/spectra (colorimetry, colour spaces, colour differences) and of the colour commands.
nacre_add_test(spectra_colorimetry_test SOURCES colorimetry_test.cpp LIBS nacre_spectra LABELS spectra)
nacre_add_test(spectra_color_difference_test SOURCES color_difference_test.cpp LIBS nacre_spectra
               LABELS spectra)
