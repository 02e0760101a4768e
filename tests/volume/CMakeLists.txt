ivie_add_test(test_volume_shared_data SOURCES test_shared_data.cpp LIBS ivie_volume TIFF::TIFF ZLIB::ZLIB)
ivie_add_test(test_volume_formats SOURCES test_formats.cpp LIBS ivie_volume TIFF::TIFF ZLIB::ZLIB)
ivie_add_test(test_volume_errors SOURCES test_errors.cpp LIBS ivie_volume TIFF::TIFF ZLIB::ZLIB)
ivie_add_test(test_volume_demo SOURCES test_demo.cpp LIBS ivie_volume)
