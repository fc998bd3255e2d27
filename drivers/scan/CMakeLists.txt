# Scans: plans and their travel-time order, the durable sample store, calibration, and the scan loop.
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
nacre_add_library(nacre_scan SOURCES plan.cpp sample_store.cpp scanner.cpp
                  PUBLIC_LIBS nacre_base nacre_drivers
                  PRIVATE_LIBS nacre_spectra PkgConfig::SQLITE3 nlohmann_json::nlohmann_json Threads::Threads)
