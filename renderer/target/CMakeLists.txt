# The error target (render.target_db): sparse-ray estimate, the ladder, the search.
add_library(ivie_target target.cpp)
target_include_directories(ivie_target PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_target PUBLIC ivie_core ivie_volume ivie_reference PRIVATE ivie_methods)
