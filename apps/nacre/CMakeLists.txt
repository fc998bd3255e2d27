# The `nacre` command-line tool. Each subcommand lives in its own cmd_<name>.cpp and registers itself
# (see cli.h), so adding a command touches no shared file. dashboard/: the live scan dashboard's server; studio/: the paint studio.
add_subdirectory(dashboard)
add_subdirectory(studio)
file(GLOB NACRE_CMD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(nacre main.cpp cli.cpp transport_options.cpp scan_online_fit.cpp scan_dashboard.cpp split_sphere_view.cpp ${NACRE_CMD_SOURCES})
target_link_libraries(nacre PRIVATE nacre_apps_deps nacre_dashboard nacre_studio CLI11::CLI11)
# The instruction set goes into --version: results differ between builds in the last digits (FMA).
if(NACRE_ARCH)
  set(nacre_arch_note "${NACRE_ARCH}")
else()
  set(nacre_arch_note "the compiler's default target")
endif()
target_compile_definitions(nacre PRIVATE NACRE_VERSION="${PROJECT_VERSION}" NACRE_ARCH_NOTE="${nacre_arch_note}")
nacre_set_warnings(nacre)

# Everything the subcommands use, in one list: the physics, the rig stack and the images.
add_library(nacre_apps_deps INTERFACE)
target_link_libraries(nacre_apps_deps INTERFACE
  nacre_base nacre_core nacre_spectra nacre_optics nacre_paint nacre_fast nacre_full nacre_fit nacre_sparkle
  nacre_render nacre_transport nacre_drivers nacre_usb nacre_serial nacre_scan nacre_sim)
