# The link protocol's model checked with Spin (spin_check.sh), and its constants tied to the code's.
if(TARGET nacre_firmware AND TARGET nacre_scan)
  add_test(NAME protocol_model_spin_check
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/spin_check.sh ${CMAKE_SOURCE_DIR}/firmware-host/protocol/link.pml)
  set_tests_properties(protocol_model_spin_check PROPERTIES TIMEOUT 600 LABELS firmware)
  nacre_add_test(protocol_model_constants_test SOURCES constants_test.cpp
                 LIBS nacre_firmware nacre_drivers nacre_scan LABELS firmware)
  target_compile_definitions(protocol_model_constants_test PRIVATE
                             NACRE_PROTOCOL_MODEL="${CMAKE_SOURCE_DIR}/firmware-host/protocol/link.pml")
endif()
