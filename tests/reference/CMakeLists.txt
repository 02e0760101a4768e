ivie_add_test(test_reference SOURCES test_reference.cpp LIBS ivie_reference)
