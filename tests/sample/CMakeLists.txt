ivie_add_test(test_preintegrate SOURCES test_preintegrate.cpp LIBS ivie_sample)
ivie_add_test(test_sharp SOURCES test_sharp.cpp LIBS ivie_sample ivie_reference)
