nacre_add_library(nacre_core SOURCES geometry.cpp csv.cpp aperture.cpp PUBLIC_LIBS Eigen3::Eigen)
