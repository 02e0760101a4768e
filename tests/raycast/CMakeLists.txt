ivie_add_test(test_raycast SOURCES test_raycast.cpp
              LIBS ivie_raycast ivie_reference ivie_metrics ivie_imageio ivie_filters ivie_gl)
