# render/: scenes, ray maps and images above the physics (model/ never includes it). See README.md.
find_package(OpenEXR REQUIRED)
find_package(PNG REQUIRED)
find_package(tinyobjloader REQUIRED)
nacre_add_library(nacre_render
  SOURCES scene.cpp light_spectra.cpp environment.cpp tracer.cpp raymap.cpp glints.cpp shade.cpp tensor_file.cpp warp2d.cpp rgl_export.cpp
  PUBLIC_LIBS nacre_core nacre_spectra nacre_sparkle Eigen3::Eigen Threads::Threads
  PRIVATE_LIBS nlohmann_json::nlohmann_json OpenEXR::OpenEXR PNG::PNG tinyobjloader::tinyobjloader)
# g++ 12 reports a false -Wrestrict inside libstdc++'s string concatenation at -O3 (GCC bug 105329), as in
# model/paint/paint_schema.cpp; only the scene parser's messages trigger it.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(scene.cpp PROPERTIES COMPILE_OPTIONS "-Wno-restrict")
endif()
