# The paper's renderer: shear-warp with stacks of 2-D textures on a headless GL context.
add_library(ivie_slices2d plan.cpp stacks.cpp shaders.cpp slices2d.cpp)
target_include_directories(ivie_slices2d PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_slices2d PUBLIC ivie_gl ivie_core ivie_volume PRIVATE ivie_sample ivie_methods)
