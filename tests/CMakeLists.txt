# Tests mirror the module layout; each folder adds its GoogleTest executables.
# ivie_add_test(NAME SOURCES... LIBS ...) makes one test executable and registers its cases.
function(ivie_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE IVIE_SHARED_DATA="${IVIE_SHARED_DATA}"
                                             IVIE_SOURCE_ROOT="${IVIE_SOURCE_ROOT}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_subdirectory(protocol)
add_subdirectory(reference)
add_subdirectory(imageio)
add_subdirectory(metrics)
add_subdirectory(gl)
add_subdirectory(shearwarp)
add_subdirectory(filters)
add_subdirectory(web_client)
add_subdirectory(volume)
add_subdirectory(tools)
add_subdirectory(slices2d)
add_subdirectory(accuracy)
add_subdirectory(server)
