# Tests of render/: scenes, ray maps, shading and images; the RGL tensor file and its warp (exchange_test);
# the `nacre raymap` / `nacre render` commands end to end; the reshading benchmark.
find_package(OpenEXR REQUIRED)  # the tests write EXR files of their own (one without R, G, B)
nacre_add_test(render_test SOURCES render_test.cpp LIBS nacre_render nacre_fast nacre_paint OpenEXR::OpenEXR)
nacre_add_test(glints_test SOURCES glints_test.cpp LIBS nacre_render nacre_fast nacre_paint nacre_sparkle SHARDS 2)
nacre_add_test(exchange_test SOURCES tensor_file_test.cpp LIBS nacre_render)
# The RGL measured-BSDF export (pbrt-v4, Mitsuba 3) against the paints' fast model.
nacre_add_test(rgl_export_test SOURCES rgl_export_test.cpp LIBS nacre_render nacre_fast nacre_paint)
add_test(NAME render_cli_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/render_cli_test.sh $<TARGET_FILE:nacre> ${NACRE_SOURCE_DATA_DIR})
set_tests_properties(render_cli_test PROPERTIES TIMEOUT 300)
nacre_add_bench(bench_render SOURCES bench_render.cpp LIBS nacre_render nacre_fast nacre_paint nacre_sparkle)
nacre_add_bench(bench_export SOURCES bench_export.cpp LIBS nacre_render nacre_fast nacre_paint)
# Fuzz targets (clang, NACRE_FUZZ; scripts/fuzz scene_fuzzer|raymap_fuzzer SECONDS).
nacre_add_fuzzer(scene_fuzzer SOURCES ${CMAKE_SOURCE_DIR}/tests/fuzz/scene_fuzzer.cpp LIBS nacre_render)
nacre_add_fuzzer(raymap_fuzzer SOURCES ${CMAKE_SOURCE_DIR}/tests/fuzz/raymap_fuzzer.cpp LIBS nacre_render)
