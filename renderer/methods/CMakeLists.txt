# The method registry: every render method's name, GL need, features and default classification,
# and the one check that refuses what a method cannot render (no renderer linked: protocol reads it).
add_library(ivie_methods methods.cpp)
target_include_directories(ivie_methods PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_methods PUBLIC ivie_core ivie_sample)
