# model/fast: the fast paint model (adding-doubling with exact single scattering). See README.md.
nacre_add_library(nacre_fast
  SOURCES quadrature.cpp adding.cpp eigen_slab.cpp fast_model.cpp slab.cpp
          internal/doubling_start.cpp internal/grid_single_scattering.cpp internal/hg_order_zero.cpp
          internal/kernel_fourier.cpp internal/kernel_samples.cpp internal/layer_optics.cpp internal/order_solve.cpp internal/order_zero_totals.cpp
          internal/polar_nodes.cpp internal/shadow_hiding.cpp internal/specular_env.cpp internal/stack_grid.cpp
  PUBLIC_LIBS nacre_core nacre_spectra nacre_optics nacre_paint Eigen3::Eigen Threads::Threads)
