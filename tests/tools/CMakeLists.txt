ivie_add_test(test_ivie_render SOURCES test_ivie_render.cpp LIBS ivie_protocol ivie_reference ivie_imageio ivie_metrics ivie_filters ivie_volume)
target_compile_definitions(test_ivie_render PRIVATE IVIE_RENDER_EXE="$<TARGET_FILE:ivie-render>")
add_dependencies(test_ivie_render ivie-render)
