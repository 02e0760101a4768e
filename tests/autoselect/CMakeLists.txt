ivie_add_test(test_autoselect SOURCES test_autoselect.cpp
              LIBS ivie_autoselect ivie_methods ivie_reference ivie_metrics ivie_gl)
