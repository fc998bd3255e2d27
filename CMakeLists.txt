# Nacre: appearance of automotive effect paints.
# One library target per folder, each depending only on the ones added before it: base/ (Status, checks,
# geometry, CSV) below everything; the physics (model/) links only the standard library and Eigen; the
# firmware (firmware-host/) links nothing of the host's; transport/ carries bytes for both the host
# (drivers/) and the simulated rig (sim/), which do not depend on each other; render/ (scenes, ray maps,
# OpenEXR and PNG images) sits above model/, and apps/ above everything.
cmake_minimum_required(VERSION 3.25)
project(Nacre VERSION 0.1.0 LANGUAGES CXX)

set(NACRE_IS_TOP_PROJECT OFF)
if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(NACRE_IS_TOP_PROJECT ON)
endif()

option(NACRE_WERROR "Treat warnings as errors" ${NACRE_IS_TOP_PROJECT})
option(NACRE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NACRE_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(NACRE_BUILD_TESTS "Build the tests" ${NACRE_IS_TOP_PROJECT})
option(NACRE_BUILD_BENCHMARKS "Build the benchmarks" ${NACRE_IS_TOP_PROJECT})
# The instruction set to build for (-march=...); empty means the compiler's default, which runs on any
# x86-64. scripts/build passes x86-64-v3 (AVX2 + FMA) when the build machine runs it: the fast model's
# small dense products gain 1.1-1.2x (docs/benchmarks/fast.md, "Instruction set").
set(NACRE_ARCH "" CACHE STRING "Target instruction set passed as -march (empty: the compiler's default)")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(NACRE_SOURCE_DATA_DIR ${CMAKE_SOURCE_DIR}/data)

include(cmake/NacreHelpers.cmake)

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)

if(NACRE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

add_subdirectory(base)
add_subdirectory(model)
add_subdirectory(firmware-host)
add_subdirectory(transport)
add_subdirectory(sim)
add_subdirectory(drivers)
add_subdirectory(drivers/scan)
add_subdirectory(drivers/usb)
add_subdirectory(drivers/serial)
add_subdirectory(render)
add_subdirectory(apps)
if(NACRE_BUILD_TESTS)
  add_subdirectory(tests)
endif()
