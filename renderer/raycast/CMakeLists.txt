# GL fragment-shader ray caster on 3-D textures (channels, shading, clipping, iso-surfaces,
# early termination, empty-space skipping).
add_library(ivie_raycast raycast.cpp)
target_include_directories(ivie_raycast PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_raycast PUBLIC ivie_gl ivie_core ivie_volume PRIVATE ivie_sample ivie_methods)
