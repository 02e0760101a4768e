# The rendering library: one target per module folder.
add_subdirectory(core)
add_subdirectory(volume)
add_subdirectory(gl)
add_subdirectory(filters)
add_subdirectory(reference)
add_subdirectory(slices2d)
add_subdirectory(imageio)
add_subdirectory(metrics)
