ivie_add_test(test_slices2d_plan SOURCES test_plan.cpp LIBS ivie_slices2d)
ivie_add_test(test_slices2d SOURCES test_slices2d.cpp LIBS ivie_slices2d ivie_methods ivie_reference ivie_imageio
              ivie_metrics)
