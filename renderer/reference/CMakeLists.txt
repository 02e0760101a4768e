# The reference renderer: CPU ray caster in double precision (ground truth).
add_library(ivie_reference reference.cpp)
target_include_directories(ivie_reference PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_reference PUBLIC ivie_core ivie_volume ivie_sample Threads::Threads)
