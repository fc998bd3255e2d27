# model/paint: the paint composition (nacre.paint/1 documents) and the optics of one flake. See README.md.
nacre_add_library(nacre_paint
  SOURCES paint.cpp paint_schema.cpp spectrum_library.cpp flake_optics.cpp formulation.cpp flake_colors.cpp
  PUBLIC_LIBS nacre_core nacre_spectra nacre_optics
  PRIVATE_LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(nacre_paint PRIVATE VALIJSON_USE_EXCEPTIONS=1)
# The schema is compiled in, so the tool validates without a data folder.
nacre_embed_text(nacre_paint kPaintSchemaJson ${CMAKE_SOURCE_DIR}/data/schema/paint.schema.json)
# g++ 12 reports a false -Wrestrict inside libstdc++'s string code as inlined from valijson's headers
# (GCC bug 105329); only the file that instantiates valijson needs it silenced.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(paint_schema.cpp PROPERTIES COMPILE_OPTIONS "-Wno-restrict")
endif()
