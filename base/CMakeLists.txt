# base: the few types every part of Nacre shares, below everything (see README.md). Links only Eigen
# (header-only, for the directions of geometry.h).
nacre_add_library(nacre_base SOURCES geometry.cpp csv.cpp text_file.cpp PUBLIC_LIBS Eigen3::Eigen)
