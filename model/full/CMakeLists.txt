# model/full: the full Monte Carlo paint model (explicit flakes) and the implicit-flake Monte Carlo.
# See README.md in this folder.
nacre_add_library(nacre_full
  SOURCES monte_carlo.cpp flake_field.cpp flake_tables.cpp
  PUBLIC_LIBS nacre_core nacre_spectra nacre_optics nacre_paint Eigen3::Eigen Threads::Threads)
