# firmware-host: see README.md in this folder.
# Both libraries build from heap-free standard headers only and link nothing of the host's; their own sources
# are compiled as on the microcontroller, without exceptions or RTTI.
set(NACRE_FIRMWARE_FLAGS -fno-exceptions -fno-rtti)

nacre_add_library(nacre_protocol SOURCES
  protocol/crc32.cpp
  protocol/errors.cpp
  protocol/frame.cpp
  protocol/messages.cpp)
target_compile_options(nacre_protocol PRIVATE ${NACRE_FIRMWARE_FLAGS})

nacre_add_library(nacre_firmware SOURCES
  firmware/config.cpp
  firmware/motion.cpp
  firmware/firmware.cpp
  firmware/motion_control.cpp
  firmware/measurement.cpp
  firmware/safety.cpp
  PUBLIC_LIBS nacre_protocol)
target_compile_options(nacre_firmware PRIVATE ${NACRE_FIRMWARE_FLAGS})
