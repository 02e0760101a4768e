# What a sample is (classification, mixing, shading, clipping, tables), once for every renderer;
# preintegrate.cpp: the pre-integrated segment table; glsl.cpp: its GLSL form for the GL methods.
add_library(ivie_sample sample.cpp preintegrate.cpp glsl.cpp)
target_include_directories(ivie_sample PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_sample PUBLIC ivie_core ivie_volume)
