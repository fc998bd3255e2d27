# Spectra and colour science: wavelength grids and tabulated spectra, the CIE observers and illuminants
# (compiled in from data/cie/), reflectance → XYZ → CIELAB / sRGB, and colour differences.
nacre_add_library(nacre_spectra
  SOURCES spectrum.cpp bands.cpp cie.cpp colorimetry.cpp color_space.cpp color_difference.cpp
  PUBLIC_LIBS nacre_core)
nacre_embed_text(nacre_spectra kCie1931Cmf1nm ${NACRE_SOURCE_DATA_DIR}/cie/cie1931_2deg_1nm_360_830.csv)
nacre_embed_text(nacre_spectra kCie1964Cmf1nm ${NACRE_SOURCE_DATA_DIR}/cie/cie1964_10deg_1nm_360_830.csv)
nacre_embed_text(nacre_spectra kCieIlluminants5nm
                 ${NACRE_SOURCE_DATA_DIR}/cie/illuminants_A_D50_D65_5nm_300_780.csv)
