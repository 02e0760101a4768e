ivie_add_test(test_slice SOURCES test_slice.cpp LIBS ivie_slice ivie_volume ivie_imageio)
