# Thin command-line programs.
add_library(ivie_cli cli.cpp)
target_include_directories(ivie_cli PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_cli PUBLIC ivie_core nlohmann_json::nlohmann_json)
add_executable(ivie-render ivie-render.cpp)
target_link_libraries(ivie-render PRIVATE ivie_protocol ivie_reference ivie_slices2d ivie_gl ivie_imageio ivie_filters ivie_volume ivie_cli ivie_autoselect)
add_executable(ivie-filter ivie-filter.cpp)
target_link_libraries(ivie-filter PRIVATE ivie_filters ivie_volume ivie_cli)
