ivie_add_test(test_methods SOURCES test_methods.cpp
              LIBS ivie_methods ivie_autoselect ivie_protocol ivie_reference)
