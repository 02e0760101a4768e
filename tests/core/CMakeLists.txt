ivie_add_test(test_text SOURCES test_text.cpp LIBS ivie_core)
ivie_add_test(test_camera SOURCES test_camera.cpp LIBS ivie_core)
ivie_add_test(test_colormap SOURCES test_colormap.cpp LIBS ivie_core)
