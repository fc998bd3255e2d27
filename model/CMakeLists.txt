# The physics. Each sub-folder is one library; none links anything but the standard library and Eigen,
# except fit/, the only one that links Ceres.
add_subdirectory(core)
add_subdirectory(spectra)
add_subdirectory(optics)
add_subdirectory(paint)
add_subdirectory(fast)
add_subdirectory(full)
add_subdirectory(fit)
