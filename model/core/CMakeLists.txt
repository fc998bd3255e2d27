nacre_add_library(nacre_core SOURCES aperture.cpp brdf_cache.cpp PUBLIC_LIBS nacre_base Eigen3::Eigen)
