# deploy/cluster.sh and deploy/nginx/ivie.conf with real servers on loopback (skips without nginx).
ivie_add_test(test_cluster SOURCES test_cluster.cpp LIBS PkgConfig::HTTPLIB nlohmann_json::nlohmann_json Threads::Threads
              STARTS_SERVER)
target_compile_definitions(test_cluster PRIVATE IVIE_BUILD_DIR="${CMAKE_BINARY_DIR}"
                                                IVIE_LOAD_EXE="$<TARGET_FILE:ivie-load>")
add_dependencies(test_cluster ivie-server ivie-load)
# The deployment files (compose, Kubernetes, systemd, Dockerfile) against ivie-server's flags, port,
# probes and metrics. Debian's python3 with python3-yaml; exit 77 = skipped without it.
find_program(IVIE_DEBIAN_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(IVIE_DEBIAN_PYTHON python3)
if(IVIE_DEBIAN_PYTHON)
  add_test(NAME deploy_manifests COMMAND ${IVIE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_manifests.py
                                         $<TARGET_FILE:ivie-server> ${IVIE_SOURCE_ROOT})
  set_tests_properties(deploy_manifests PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
  ivie_starts_server(deploy_manifests)
endif()
# deploy/nginx/ivie-tls.conf: TLS termination, HSTS and Secure cookies on loopback with a
# certificate made at test time (skips without nginx, openssl or curl).
ivie_add_test(test_tls SOURCES test_tls.cpp STARTS_SERVER)
target_compile_definitions(test_tls PRIVATE IVIE_SERVER_EXE="$<TARGET_FILE:ivie-server>")
add_dependencies(test_tls ivie-server)
