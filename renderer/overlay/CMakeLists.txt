# Scale bar, axes triad and box outline burned into frames, with a small embedded bitmap font.
add_library(ivie_overlay font.cpp overlay.cpp)
target_include_directories(ivie_overlay PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_overlay PUBLIC ivie_core)
