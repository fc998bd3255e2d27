# The serial backend of the rig transport (libserialport).
pkg_check_modules(LIBSERIALPORT REQUIRED IMPORTED_TARGET libserialport)
nacre_add_library(nacre_serial SOURCES serial_transport.cpp PUBLIC_LIBS nacre_transport PRIVATE_LIBS PkgConfig::LIBSERIALPORT)
