ivie_add_test(test_server_units SOURCES test_units.cpp LIBS ivie_server_http ivie_server_pool ivie_server_adaptive)
ivie_add_test(test_server_http SOURCES test_http.cpp LIBS ivie_server_http ivie_imageio ivie_filters PkgConfig::HTTPLIB)
ivie_add_test(test_server_render SOURCES test_render.cpp
              LIBS ivie_server_http ivie_server_methods ivie_slices2d ivie_reference ivie_metrics ivie_imageio ivie_filters PkgConfig::HTTPLIB)
