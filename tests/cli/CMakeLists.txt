# Tests of the `nacre` tool as a whole: what every command does with bad input (unknown commands, option
# ranges, non-finite numbers, directories for files, an unreachable or refusing rig).
if(NOT NACRE_SANITIZE)
  # Not in the sanitizer build, for the same reason as fit_scan_cli_test: the instrumented simulator
  # cannot answer the rig protocol's request deadline.
  add_test(NAME nacre_cli_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:nacre> ${NACRE_SOURCE_DATA_DIR})
  set_tests_properties(nacre_cli_test PROPERTIES TIMEOUT 300)
  add_test(NAME sim_full_model_cli_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_full_test.sh $<TARGET_FILE:nacre> ${NACRE_SOURCE_DATA_DIR})
  set_tests_properties(sim_full_model_cli_test PROPERTIES TIMEOUT 300)
endif()
nacre_label_tests()
