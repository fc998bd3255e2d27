nacre_add_library(nacre_core SOURCES geometry.cpp csv.cpp aperture.cpp text_file.cpp PUBLIC_LIBS Eigen3::Eigen)
