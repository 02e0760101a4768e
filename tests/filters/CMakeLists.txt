ivie_add_test(test_filters_ops SOURCES test_ops.cpp LIBS ivie_filters)
