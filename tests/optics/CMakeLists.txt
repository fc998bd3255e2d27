nacre_add_test(optics_fresnel_test SOURCES fresnel_test.cpp LIBS nacre_optics LABELS optics)
