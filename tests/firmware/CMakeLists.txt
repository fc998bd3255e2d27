# Tests of the rig protocol and the controller firmware (stepped with simulated time on a test HAL).
nacre_add_test(firmware_protocol_test SOURCES protocol_test.cpp LIBS nacre_protocol LABELS firmware)
nacre_add_test(firmware_behaviour_test SOURCES firmware_test.cpp LIBS nacre_firmware LABELS firmware)
nacre_add_test(firmware_random_test SOURCES firmware_random_test.cpp LIBS nacre_firmware LABELS firmware
               TIMEOUT 120)
nacre_add_test(firmware_memory_test SOURCES firmware_memory_test.cpp LIBS nacre_firmware LABELS firmware)
nacre_add_fuzzer(firmware_frame_fuzzer SOURCES ${CMAKE_SOURCE_DIR}/tests/fuzz/frame_fuzzer.cpp
                 LIBS nacre_firmware SECONDS 5)
