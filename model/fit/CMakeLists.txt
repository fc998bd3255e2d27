# model/fit: fitting a paint composition to measured BRDF samples (the only library that links Ceres).
# See README.md in this folder.
find_package(Ceres REQUIRED)
# Debian's Ceres package file names the static libceres.a, built for plain x86-64. Linked statically, its
# copies of Eigen's templates (16-byte heap alignment, malloc) and ours (x86-64-v3: 32 bytes, Eigen's own
# allocator) meet in one executable and the linker keeps one of each, so a block allocated by one copy was
# freed by the other (a heap overflow under ASan in render/environment.cpp, then a segfault of
# `nacre raymap` in the Release build). The shared libceres.so exports none of Eigen's symbols and keeps
# its own: link that one, with the package's usage requirements (headers, glog) unchanged.
find_library(NACRE_CERES_SHARED NAMES libceres.so)
if(NOT NACRE_CERES_SHARED)
  message(FATAL_ERROR "libceres.so not found: install libceres-dev (scripts/setup)")
endif()
get_target_property(_nacre_ceres_configs Ceres::ceres IMPORTED_CONFIGURATIONS)
foreach(_config IN LISTS _nacre_ceres_configs)
  set_target_properties(Ceres::ceres PROPERTIES IMPORTED_LOCATION_${_config} "${NACRE_CERES_SHARED}")
endforeach()
set_target_properties(Ceres::ceres PROPERTIES IMPORTED_LOCATION "${NACRE_CERES_SHARED}")
nacre_add_library(nacre_fit
  SOURCES parameters.cpp samples.cpp fitter.cpp report.cpp
  PUBLIC_LIBS nacre_core nacre_spectra nacre_paint nacre_fast
  PRIVATE_LIBS Ceres::ceres nlohmann_json::nlohmann_json)
