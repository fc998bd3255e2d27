# model/sparkle: the flakes as discrete glints, the texture camera and the sparkle and graininess figures.
# See README.md.
nacre_add_library(nacre_sparkle
  SOURCES flake_field.cpp texture_camera.cpp
  PUBLIC_LIBS nacre_core nacre_spectra nacre_optics nacre_paint Eigen3::Eigen Threads::Threads)
