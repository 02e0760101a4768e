add_library(ivie_protocol scene.cpp)
target_include_directories(ivie_protocol PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_protocol PUBLIC ivie_core ivie_filters nlohmann_json::nlohmann_json
                      PRIVATE ivie_methods)

# The scene's display defaults for a volume (channel colours, automatic contrast) as scene JSON.
add_subdirectory(display)
