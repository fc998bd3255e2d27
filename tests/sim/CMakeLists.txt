# Tests of the simulated rig hardware (sim/): device physics, noise statistics, faults, the HAL.
nacre_add_test(sim_devices_test SOURCES devices_test.cpp LIBS nacre_sim)
nacre_add_test(sim_hal_test SOURCES hal_test.cpp LIBS nacre_sim)
