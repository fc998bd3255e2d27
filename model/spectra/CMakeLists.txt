nacre_add_library(nacre_spectra SOURCES spectrum.cpp PUBLIC_LIBS nacre_core)
