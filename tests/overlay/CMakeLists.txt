ivie_add_test(test_overlay SOURCES test_overlay.cpp LIBS ivie_overlay ivie_imageio)
