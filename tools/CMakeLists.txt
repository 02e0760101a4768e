# Thin command-line programs.
add_executable(ivie-render ivie-render.cpp)
target_link_libraries(ivie-render PRIVATE ivie_protocol ivie_reference ivie_imageio ivie_filters ivie_volume)
