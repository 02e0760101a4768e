# Display defaults: channel colours and automatic contrast, as the scene's `channels` JSON.
add_library(ivie_display defaults.cpp)
target_include_directories(ivie_display PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_display PUBLIC ivie_volume nlohmann_json::nlohmann_json)
