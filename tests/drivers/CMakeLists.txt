# Tests of the host side (drivers/) against the simulated rig: end to end over the in-process link, a socket
# and a `nacre sim` child process; fault injection; the transport. bench_rig measures the host's overhead.
nacre_add_test(drivers_e2e_test SOURCES e2e_test.cpp LIBS nacre_sim nacre_drivers TIMEOUT 120)
target_compile_definitions(drivers_e2e_test PRIVATE NACRE_BINARY="$<TARGET_FILE:nacre>")
add_dependencies(drivers_e2e_test nacre)
nacre_add_test(drivers_faults_test SOURCES faults_test.cpp LIBS nacre_sim nacre_drivers TIMEOUT 120)
nacre_add_bench(bench_rig SOURCES bench_rig.cpp LIBS nacre_sim nacre_drivers)
nacre_add_test(drivers_transport_test SOURCES transport_test.cpp LIBS nacre_drivers)
nacre_add_test(drivers_e2e_paint_test SOURCES e2e_paint_test.cpp LIBS nacre_sim nacre_drivers nacre_fast nacre_paint
               TIMEOUT 120)
