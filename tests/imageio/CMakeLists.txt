ivie_add_test(test_imageio SOURCES test_imageio.cpp LIBS ivie_imageio ivie_metrics)
