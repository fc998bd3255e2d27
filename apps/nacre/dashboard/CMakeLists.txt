# The live scan dashboard's web server (cpp-httplib, Debian's libcpp-httplib-dev) and its page, compiled
# into the tool (nacre::embedded::dashboard_page_html and dashboard_page_js).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
nacre_add_library(nacre_dashboard SOURCES server.cpp
                  PUBLIC_LIBS nacre_base Threads::Threads
                  PRIVATE_LIBS PkgConfig::HTTPLIB)
nacre_embed_text(nacre_dashboard dashboard_page_html ${CMAKE_CURRENT_SOURCE_DIR}/page.html)
nacre_embed_text(nacre_dashboard dashboard_page_js ${CMAKE_CURRENT_SOURCE_DIR}/page.js)
# Where Debian's libjs-chart.js puts Chart.js (the UMD build); read when a dashboard starts.
target_compile_definitions(nacre_dashboard PRIVATE
                           NACRE_CHART_JS="/usr/share/javascript/chart.js/chart.min.js")
