# The drivers' real libusb and libserialport code against umockdev-faked devices. Without umockdev the
# test is built as a program that reports itself skipped (CTest SKIP_RETURN_CODE 77), never passed.
pkg_check_modules(UMOCKDEV umockdev-1.0>=0.16 IMPORTED_TARGET)
if(UMOCKDEV_FOUND)
  add_library(nacre_fake_devices STATIC fake_usb_rig.cpp fake_serial_rig.cpp)
  target_include_directories(nacre_fake_devices PUBLIC ${NACRE_ROOT_DIR})
  target_link_libraries(nacre_fake_devices PUBLIC PkgConfig::UMOCKDEV)
  nacre_set_warnings(nacre_fake_devices)
  add_executable(transports_test transports_test.cpp)
  target_link_libraries(transports_test PRIVATE nacre_fake_devices nacre_usb nacre_serial nacre_scan nacre_drivers nacre_sim GTest::gtest)
  nacre_set_warnings(transports_test)
  add_test(NAME transports_test COMMAND transports_test --gtest_brief=1)
  # ASan must not insist on being first: umockdev's preload library is.
  set_tests_properties(transports_test PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77
                       ENVIRONMENT "ASAN_OPTIONS=verify_asan_link_order=0:detect_leaks=0")
  # Spectra per second through each real transport against the link limit (docs/benchmarks/rig.md).
  nacre_add_bench(bench_transports SOURCES bench_transports.cpp LIBS nacre_fake_devices nacre_usb nacre_serial nacre_drivers nacre_sim)
else()
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/skip.cpp
       "#include <cstdio>\nint main() { std::puts(\"umockdev not found: SKIPPED\"); return 77; }\n")
  add_executable(transports_test ${CMAKE_CURRENT_BINARY_DIR}/skip.cpp)
  add_test(NAME transports_test COMMAND transports_test)
  set_tests_properties(transports_test PROPERTIES SKIP_RETURN_CODE 77)
endif()
nacre_label_tests()
