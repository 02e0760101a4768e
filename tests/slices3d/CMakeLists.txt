ivie_add_test(test_slices3d SOURCES test_slices3d.cpp
              LIBS ivie_slices3d ivie_methods ivie_reference ivie_metrics ivie_imageio ivie_gl)
