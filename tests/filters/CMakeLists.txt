ivie_add_test(test_filters_ops SOURCES test_ops.cpp LIBS ivie_filters)
ivie_add_test(test_filters_chain SOURCES test_chain.cpp LIBS ivie_filters)
ivie_add_test(test_filters_evaluator SOURCES test_evaluator.cpp LIBS ivie_filters)
ivie_add_test(test_filters_boundary SOURCES test_boundary.cpp LIBS ivie_filters)
