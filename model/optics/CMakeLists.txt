# model/optics: see README.md in this folder.
nacre_add_library(nacre_optics SOURCES fresnel.cpp PUBLIC_LIBS nacre_core nacre_spectra)
set_property(GLOBAL APPEND PROPERTY NACRE_APP_LIBS nacre_optics)
