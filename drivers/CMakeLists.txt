# drivers: the host side of the rig: the protocol client and the rig API over any transport (transport/;
# the USB and serial backends are in usb/ and serial/). Links no model code: only nacre_base, nacre_transport
# and nacre_protocol for the wire. See README.md.
nacre_add_library(nacre_drivers
  SOURCES client.cpp rig.cpp
  PUBLIC_LIBS nacre_base nacre_transport nacre_protocol)
