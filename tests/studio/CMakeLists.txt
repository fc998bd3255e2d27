# Tests of the paint studio (docs/studio.md): its pieces (fields and ranges, file names, changes, saving),
# then the page in headless Chromium against `nacre studio`; and its benchmark.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
nacre_add_test(studio_test SOURCES studio_test.cpp LIBS nacre_studio nlohmann_json::nlohmann_json)
nacre_add_bench(bench_studio SOURCES bench_studio.cpp LIBS nacre_studio nlohmann_json::nlohmann_json PkgConfig::HTTPLIB)
if(NOT NACRE_SANITIZE)
  # Like dashboard_scan_test: the browser test is left out of the sanitizer build.
  add_test(NAME studio_browser_test
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/studio_test.sh $<TARGET_FILE:nacre> ${NACRE_SOURCE_DATA_DIR})
  set_tests_properties(studio_browser_test PROPERTIES TIMEOUT 120)
endif()
