ivie_add_test(test_text SOURCES test_text.cpp LIBS ivie_core)
