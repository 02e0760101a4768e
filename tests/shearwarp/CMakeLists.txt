ivie_add_test(test_shearwarp SOURCES test_shearwarp.cpp
              LIBS ivie_shearwarp ivie_reference ivie_metrics ivie_imageio ivie_filters)
ivie_add_test(test_shearwarp_microscopy SOURCES test_microscopy.cpp
              LIBS ivie_shearwarp ivie_reference ivie_sample ivie_metrics ivie_imageio)
ivie_add_test(test_shearwarp_skip SOURCES test_skip.cpp LIBS ivie_shearwarp)
