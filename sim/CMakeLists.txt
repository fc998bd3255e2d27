# sim: the simulated rig hardware (HAL implementation over simulated motors, lamp, spectrometer, temperature
# and the sample's BRDF), with fault injection and the socket server of `nacre sim`. See README.md.
set(NACRE_SIM_SOURCES white_tile.cpp devices.cpp spectrometer.cpp faults.cpp)
set(NACRE_SIM_LIBS nacre_core nacre_spectra nacre_drivers Threads::Threads)
if(TARGET nacre_firmware)
  list(APPEND NACRE_SIM_SOURCES rig.cpp server.cpp sim_link.cpp)
  list(APPEND NACRE_SIM_LIBS nacre_firmware)
endif()
nacre_add_library(nacre_sim SOURCES ${NACRE_SIM_SOURCES} PUBLIC_LIBS ${NACRE_SIM_LIBS})
set_property(GLOBAL APPEND PROPERTY NACRE_APP_LIBS nacre_sim)
