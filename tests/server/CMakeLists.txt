ivie_add_test(test_server_query SOURCES test_query.cpp LIBS ivie_server_http)
ivie_add_test(test_server_hardening SOURCES test_hardening.cpp LIBS ivie_server_http ivie_filters PkgConfig::HTTPLIB
              TIFF::TIFF ZLIB::ZLIB)
ivie_add_test(test_server_units SOURCES test_units.cpp LIBS ivie_server_http ivie_server_pool ivie_server_adaptive)
ivie_add_test(test_server_http SOURCES test_http.cpp LIBS ivie_server_http ivie_imageio ivie_filters PkgConfig::HTTPLIB)
ivie_add_test(test_server_render SOURCES test_render.cpp
              LIBS ivie_server_http ivie_server_methods ivie_slices2d ivie_reference ivie_metrics ivie_imageio ivie_filters PkgConfig::HTTPLIB
                   TIFF::TIFF ZLIB::ZLIB)
# The bad-input corpus (issue 9) is one ctest: its ~1000 cases share one server per kind in one
# process (~20 ms a case; a process per case would spend ~250 ms each starting a server). The
# raw-socket and slow-client tests are registered one by one.
add_executable(test_server_bad_input test_bad_input.cpp)
target_link_libraries(test_server_bad_input PRIVATE ivie_server_http ivie_filters PkgConfig::HTTPLIB
                      GTest::gtest GTest::gtest_main)
# Strict: a case listed as a known failure (none are now) fails instead of skipping.
add_test(NAME BadInputCorpus COMMAND test_server_bad_input --gtest_filter=Corpus/*)
set_tests_properties(BadInputCorpus PROPERTIES TIMEOUT 600 ENVIRONMENT IVIE_BAD_INPUT_STRICT=1)
gtest_discover_tests(test_server_bad_input TEST_FILTER "-Corpus/*" DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 120 ENVIRONMENT IVIE_BAD_INPUT_STRICT=1)
ivie_add_test(test_server_views SOURCES test_views.cpp LIBS ivie_server_http ivie_imageio ivie_overlay ivie_display PkgConfig::HTTPLIB)
ivie_add_test(test_server_channels SOURCES test_channels.cpp
              LIBS ivie_server_http ivie_server_methods ivie_imageio ivie_filters PkgConfig::HTTPLIB)
target_compile_definitions(test_server_channels PRIVATE IVIE_RENDER_EXE="$<TARGET_FILE:ivie-render>")
add_dependencies(test_server_channels ivie-render)
ivie_add_test(test_server_affinity SOURCES test_affinity.cpp LIBS ivie_server_http PkgConfig::HTTPLIB)
# Who may use the server (issue 14): tokens, cookies, roles, owned sessions; and the real program.
ivie_add_test(test_server_access SOURCES test_access.cpp LIBS ivie_server_http PkgConfig::HTTPLIB
              STARTS_SERVER)
target_compile_definitions(test_server_access PRIVATE IVIE_SERVER_EXE="$<TARGET_FILE:ivie-server>")
add_dependencies(test_server_access ivie-server)
# The store with OME-Zarr folders (issue 20): the store library alone, no HTTP.
ivie_add_test(test_server_store_zarr SOURCES test_store_zarr.cpp LIBS ivie_server_http ivie_server_store ivie_zarr
              ivie_imageio PkgConfig::HTTPLIB TIFF::TIFF ZLIB::ZLIB)
# A pyramid's stills at the level their view needs (issue 20, item 4): real renderers.
ivie_add_test(test_server_levels SOURCES test_levels.cpp
              LIBS ivie_server_http ivie_server_methods ivie_metrics ivie_imageio ivie_filters ivie_zarr
                   PkgConfig::HTTPLIB TIFF::TIFF ZLIB::ZLIB)
