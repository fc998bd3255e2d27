nacre_add_library(nacre_core SOURCES geometry.cpp csv.cpp PUBLIC_LIBS Eigen3::Eigen)
