# Tests mirror the module layout; each folder adds its GoogleTest executables.
# ivie_add_test(NAME SOURCES... LIBS ... [STARTS_SERVER]) makes one test executable and registers
# its cases; STARTS_SERVER: they run ivie-server processes (ivie_starts_server below); USES_AUTO:
# they render with render.method "auto" (both read the suite's calibration).
function(ivie_add_test name)
  cmake_parse_arguments(T "STARTS_SERVER;USES_AUTO" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE IVIE_SHARED_DATA="${IVIE_SHARED_DATA}"
                                             IVIE_SOURCE_ROOT="${IVIE_SOURCE_ROOT}")
  set(server_properties)
  if(T_STARTS_SERVER OR T_USES_AUTO)
    set(server_properties FIXTURES_REQUIRED auto_calibration
                          ENVIRONMENT XDG_CACHE_HOME=${IVIE_TEST_CACHE})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ${server_properties})
endfunction()

# render.method "auto"'s calibration, measured once for the whole suite into the build folder
# (as a deployment measures once per machine): every test that starts ivie-server reads it from
# there, rather than each server measuring at once on a fresh machine beside the other tests.
set(IVIE_TEST_CACHE ${CMAKE_BINARY_DIR}/test_cache)
if(TARGET ivie-render)
  add_test(NAME auto_calibration
           COMMAND ivie-render --scene ${IVIE_SOURCE_ROOT}/tools/demo_scene.json --method auto
                   --out ${IVIE_TEST_CACHE}/calibrated.png)
  set_tests_properties(auto_calibration PROPERTIES FIXTURES_SETUP auto_calibration TIMEOUT 600
                       ENVIRONMENT XDG_CACHE_HOME=${IVIE_TEST_CACHE})
endif()
# Marks script tests that run ivie-server: they read the suite's calibration.
function(ivie_starts_server)
  set_tests_properties(${ARGN} PROPERTIES FIXTURES_REQUIRED auto_calibration
                       ENVIRONMENT XDG_CACHE_HOME=${IVIE_TEST_CACHE})
endfunction()

add_subdirectory(core)
add_subdirectory(sample)
add_subdirectory(methods)
# Each library #includes only the modules it links (tools/check_includes.py).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME check_includes
         COMMAND Python3::Interpreter ${IVIE_SOURCE_ROOT}/tools/check_includes.py ${IVIE_SOURCE_ROOT})
add_subdirectory(protocol)
add_subdirectory(reference)
add_subdirectory(imageio)
add_subdirectory(metrics)
add_subdirectory(gl)
add_subdirectory(shearwarp)
add_subdirectory(filters)
add_subdirectory(web_client)
add_subdirectory(volume)
add_subdirectory(zarr)
add_subdirectory(tools)
add_subdirectory(slices2d)
add_subdirectory(accuracy)
add_subdirectory(server)
add_subdirectory(autoselect)
add_subdirectory(raycast)
add_subdirectory(slices3d)
add_subdirectory(deploy)
add_subdirectory(api)
add_subdirectory(clients)
add_subdirectory(overlay)
add_subdirectory(orthoview)
add_subdirectory(upload)
add_subdirectory(auth)
add_subdirectory(target)
