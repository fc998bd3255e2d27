# The USB backend of the rig transport (libusb-1.0).
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
nacre_add_library(nacre_usb SOURCES usb_transport.cpp PUBLIC_LIBS nacre_transport PRIVATE_LIBS PkgConfig::LIBUSB)
