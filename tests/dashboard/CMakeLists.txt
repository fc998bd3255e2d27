# Tests of the live scan dashboard (docs/dashboard.md): its server's pieces, and the page in headless
# Chromium during a scan against `nacre sim`.
nacre_add_test(dashboard_server_test SOURCES server_test.cpp LIBS nacre_dashboard)
if(NOT NACRE_SANITIZE)
  # Not in the sanitizer build, for the same reason as fit_scan_cli_test: the instrumented simulator
  # cannot answer the rig protocol's request deadline.
  add_test(NAME dashboard_scan_test
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/dashboard_test.sh $<TARGET_FILE:nacre> ${NACRE_SOURCE_DATA_DIR})
  set_tests_properties(dashboard_scan_test PROPERTIES TIMEOUT 180)
endif()
