add_subdirectory(nacre)
