# GL view-aligned slices through one 3-D texture of the field.
add_library(ivie_slices3d slices3d.cpp)
target_include_directories(ivie_slices3d PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_slices3d PUBLIC ivie_gl ivie_core ivie_volume PRIVATE ivie_sample ivie_methods)
