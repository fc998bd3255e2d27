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

# Everything the subcommands use; an interface target so that the list lives in one place.
add_library(nacre_apps_deps INTERFACE)
target_link_libraries(nacre_apps_deps INTERFACE nacre_core nacre_spectra)
# Folders append to NACRE_APP_LIBS (a global property) as their libraries appear.
get_property(app_libs GLOBAL PROPERTY NACRE_APP_LIBS)
target_link_libraries(nacre_apps_deps INTERFACE ${app_libs})
