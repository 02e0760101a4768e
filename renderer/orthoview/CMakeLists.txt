# Orthogonal slice views of the chain output, classified by the colour maps.
add_library(ivie_orthoview orthoview.cpp)
target_include_directories(ivie_orthoview PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_orthoview PUBLIC ivie_core PRIVATE ivie_sample)
