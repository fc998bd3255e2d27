# The paint studio (docs/studio.md): the state behind `nacre studio` (the ray map, the edited paint's
# model, CIELAB against the reference, saving) and its page, served by the dashboard's server.
find_package(PNG REQUIRED)
nacre_add_library(nacre_studio SOURCES studio.cpp
                  PUBLIC_LIBS nacre_dashboard nacre_core nacre_render nacre_fast nacre_paint nacre_fit nacre_spectra
                  PRIVATE_LIBS nlohmann_json::nlohmann_json PNG::PNG)
nacre_embed_text(nacre_studio studio_page_html ${CMAKE_CURRENT_SOURCE_DIR}/page.html)
nacre_embed_text(nacre_studio studio_page_js ${CMAKE_CURRENT_SOURCE_DIR}/page.js)
