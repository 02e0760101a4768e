# clients/python/ivie_client.py against a real ivie-server. Debian's python3 with python3-numpy;
# exit 77 = skipped without it.
find_program(IVIE_DEBIAN_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(IVIE_DEBIAN_PYTHON python3)
if(IVIE_DEBIAN_PYTHON AND TARGET ivie-server)
  add_test(NAME python_client COMMAND ${IVIE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_python_client.py
                                      $<TARGET_FILE:ivie-server> ${IVIE_SOURCE_ROOT})
  set_tests_properties(python_client PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  ivie_starts_server(python_client)
endif()
