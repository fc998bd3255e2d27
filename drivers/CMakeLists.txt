# drivers: the host side of the rig: transports (socket now; USB and serial later), the protocol client and
# the rig API. Links no model code (only nacre_core for Status and nacre_protocol for the wire). See README.md.
nacre_add_library(nacre_drivers
  SOURCES socket_transport.cpp client.cpp rig.cpp
  PUBLIC_LIBS nacre_core nacre_protocol)
set_property(GLOBAL APPEND PROPERTY NACRE_APP_LIBS nacre_drivers)
