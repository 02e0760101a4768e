# What a sample is (classification, mixing, shading, clipping, tables), once for every renderer.
add_library(ivie_sample sample.cpp)
target_include_directories(ivie_sample PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_sample PUBLIC ivie_core ivie_volume)
