ivie_add_test(test_accuracy SOURCES test_accuracy.cpp
              LIBS ivie_slices2d ivie_gl ivie_reference ivie_filters ivie_metrics ivie_imageio ivie_volume)
ivie_add_test(test_suite SOURCES test_suite.cpp USES_AUTO
              LIBS ivie_autoselect ivie_methods ivie_reference ivie_metrics ivie_imageio ivie_gl ivie_volume)
