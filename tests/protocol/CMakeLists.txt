ivie_add_test(test_scene SOURCES test_scene.cpp LIBS ivie_protocol)
ivie_add_test(test_microscopy_scene SOURCES test_microscopy.cpp LIBS ivie_protocol)
add_subdirectory(display)
