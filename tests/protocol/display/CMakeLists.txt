ivie_add_test(test_display SOURCES test_defaults.cpp LIBS ivie_display)
