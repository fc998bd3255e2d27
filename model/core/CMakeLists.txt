nacre_add_library(nacre_core SOURCES geometry.cpp csv.cpp aperture.cpp text_file.cpp brdf_cache.cpp PUBLIC_LIBS Eigen3::Eigen)
