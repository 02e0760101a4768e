ivie_add_test(test_scene SOURCES test_scene.cpp LIBS ivie_protocol)
