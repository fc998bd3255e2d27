# sim: the simulated rig hardware (HAL implementation over simulated motors, lamp, spectrometer, temperature
# and the sample's BRDF), with fault injection and the socket server of `nacre sim`. It runs the real
# firmware and serves it over nacre_transport; it links nothing of the host's drivers. See README.md.
nacre_add_library(nacre_sim
  SOURCES white_tile.cpp devices.cpp spectrometer.cpp faults.cpp rig.cpp server.cpp sim_link.cpp
  PUBLIC_LIBS nacre_core nacre_spectra nacre_transport nacre_firmware Threads::Threads)
