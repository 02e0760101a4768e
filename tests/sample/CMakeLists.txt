ivie_add_test(test_preintegrate SOURCES test_preintegrate.cpp LIBS ivie_sample)
ivie_add_test(test_sharp SOURCES test_sharp.cpp LIBS ivie_sample ivie_volume)
ivie_add_test(test_sample SOURCES test_sample.cpp LIBS ivie_sample ivie_volume)
ivie_add_test(test_channels SOURCES test_channels.cpp
              LIBS ivie_protocol ivie_autoselect ivie_methods ivie_reference ivie_metrics ivie_imageio ivie_gl)
ivie_add_test(test_glsl SOURCES test_glsl.cpp LIBS ivie_sample ivie_gl)
