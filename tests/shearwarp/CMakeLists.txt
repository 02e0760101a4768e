ivie_add_test(test_shearwarp SOURCES test_shearwarp.cpp
              LIBS ivie_shearwarp ivie_reference ivie_metrics ivie_imageio ivie_filters)
