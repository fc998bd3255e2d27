# model/fit: fitting a paint composition to measured BRDF samples (the only library that links Ceres).
# See README.md in this folder.
find_package(Ceres REQUIRED)
set(NACRE_FIT_LIBS nacre_core nacre_spectra nacre_paint)
if(TARGET nacre_fast)
  list(APPEND NACRE_FIT_LIBS nacre_fast)
endif()
nacre_add_library(nacre_fit
  SOURCES parameters.cpp samples.cpp fitter.cpp report.cpp
  PUBLIC_LIBS ${NACRE_FIT_LIBS}
  PRIVATE_LIBS Ceres::ceres nlohmann_json::nlohmann_json)
set_property(GLOBAL APPEND PROPERTY NACRE_APP_LIBS nacre_fit)
