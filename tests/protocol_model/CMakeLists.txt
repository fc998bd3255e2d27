# The link protocol's model checked with Spin (spin_check.sh), and its constants tied to the code's.
# The Spin check compiles and runs its own verifier, independent of this build's flags: once, in the
# Release pass (it took 78 s more of the sanitizer pass's share of the CI's 45 minutes).
if(NOT NACRE_SANITIZE)
  add_test(NAME protocol_model_spin_check
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/spin_check.sh ${CMAKE_SOURCE_DIR}/firmware-host/protocol/link.pml)
  set_tests_properties(protocol_model_spin_check PROPERTIES TIMEOUT 600 LABELS firmware)
endif()
nacre_add_test(protocol_model_constants_test SOURCES constants_test.cpp
               LIBS nacre_firmware nacre_drivers nacre_scan LABELS firmware)
target_compile_definitions(protocol_model_constants_test PRIVATE
                           NACRE_PROTOCOL_MODEL="${CMAKE_SOURCE_DIR}/firmware-host/protocol/link.pml")
