# Browser tests of the web client: node drives Debian's chromium (playwright-core) against a real
# ivie-server that the test starts. Depends on: node, ivie-server, deploy/install-deps.sh (chromium,
# tests/web_client/node_modules); skips (exit 77) when chromium or node_modules are missing.
find_program(IVIE_NODE node)
if(IVIE_NODE)
  # The browser-free modules (camera maths, links, colour maps, ZIP) need neither server nor browser.
  add_test(NAME web_client_modules COMMAND ${IVIE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/modules.test.mjs)
  set_tests_properties(web_client_modules PROPERTIES TIMEOUT 60)
endif()
if(IVIE_NODE AND TARGET ivie-server)
  # --port 0: the test picks a free loopback port (other servers may run beside it under ctest -j).
  add_test(NAME web_client
           COMMAND ${IVIE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/client.test.mjs
                   --server $<TARGET_FILE:ivie-server> --port 0
                   --web-root ${IVIE_SOURCE_ROOT}/web_client
                   --shots ${CMAKE_BINARY_DIR}/web_screenshots)
  # TIMEOUT: up to 180 s of waiting for "auto"'s first calibration on a loaded machine, then the pages.
  # Alone: beside the soak (ctest -j2 runs them last, together) its stills waited past the page's
  # 30 s (CI of 2026-12-22: the lit demo's first still climbs the error target's rungs).
  set_tests_properties(web_client PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS browser RUN_SERIAL TRUE)
  ivie_starts_server(web_client)
  # Access with a token (issue 14): the token page, the cookie exchange, a drag with the cookie.
  add_test(NAME web_client_auth
           COMMAND ${IVIE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/auth.test.mjs
                   --server $<TARGET_FILE:ivie-server>
                   --web-root ${IVIE_SOURCE_ROOT}/web_client
                   --shots ${CMAKE_BINARY_DIR}/web_screenshots)
  set_tests_properties(web_client_auth PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS browser RUN_SERIAL TRUE)
  ivie_starts_server(web_client_auth)
endif()
