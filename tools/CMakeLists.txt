# Thin command-line programs.
add_executable(ivie-render ivie-render.cpp)
target_link_libraries(ivie-render PRIVATE ivie_protocol ivie_reference ivie_slices2d ivie_gl ivie_imageio ivie_filters ivie_volume)
add_executable(ivie-filter ivie-filter.cpp)
target_link_libraries(ivie-filter PRIVATE ivie_filters ivie_volume)
