# render.method "auto": calibrated, cached choice of the fastest method meeting an error target.
add_library(ivie_autoselect autoselect.cpp)
target_include_directories(ivie_autoselect PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_autoselect PUBLIC ivie_core ivie_volume ivie_gl nlohmann_json::nlohmann_json
                      PRIVATE ivie_methods ivie_reference ivie_shearwarp ivie_slices2d ivie_slices3d ivie_raycast
                      ivie_metrics)
