# Orthogonal slice views of the chain output, classified by the colour maps.
add_library(ivie_slice slice.cpp)
target_include_directories(ivie_slice PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_slice PUBLIC ivie_core PRIVATE ivie_sample)
