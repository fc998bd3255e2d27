# Tests of model/core: the instrument's aperture and the disk cache of a slow BRDF.
nacre_add_test(core_test SOURCES aperture_test.cpp brdf_cache_test.cpp LIBS nacre_core)
