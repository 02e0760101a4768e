# protocol/openapi.yaml against the code, a real ivie-server and the documents' examples.
# Debian's python3 (python3-yaml, python3-jsonschema); exit 77 = skipped when they are missing.
find_program(IVIE_DEBIAN_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(IVIE_DEBIAN_PYTHON python3)
if(IVIE_DEBIAN_PYTHON AND TARGET ivie-server)
  add_test(NAME openapi COMMAND ${IVIE_DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_openapi.py
                                $<TARGET_FILE:ivie-server> ${IVIE_SOURCE_ROOT})
  set_tests_properties(openapi PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  ivie_starts_server(openapi)
endif()
