# deploy/cluster.sh and deploy/nginx/ivie.conf with real servers on loopback (skips without nginx).
ivie_add_test(test_cluster SOURCES test_cluster.cpp LIBS PkgConfig::HTTPLIB nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(test_cluster PRIVATE IVIE_BUILD_DIR="${CMAKE_BINARY_DIR}"
                                                IVIE_LOAD_EXE="$<TARGET_FILE:ivie-load>")
add_dependencies(test_cluster ivie-server ivie-load)
