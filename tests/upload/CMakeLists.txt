ivie_add_test(test_upload SOURCES test_upload.cpp LIBS ivie_server_http ivie_server_upload PkgConfig::HTTPLIB)
