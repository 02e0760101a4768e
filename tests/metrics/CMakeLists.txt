ivie_add_test(test_metrics SOURCES test_metrics.cpp LIBS ivie_metrics)
