# Tests of model/fit: parameter paths and bounds, the samples format, derivatives, bounds, robust loss,
# multi-start, covariance and recovery of known compositions from synthetic data.
nacre_add_test(fit_parameters_test SOURCES parameters_test.cpp LIBS nacre_fit)
nacre_add_test(fit_samples_test SOURCES samples_test.cpp LIBS nacre_fit)
nacre_add_test(fit_fitter_test SOURCES fitter_test.cpp LIBS nacre_fit)
