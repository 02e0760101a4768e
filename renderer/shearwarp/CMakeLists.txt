# Shear-warp (Lacroute-Levoy) CPU volume renderer.
add_library(ivie_shearwarp factor.cpp skip.cpp classify.cpp caches.cpp plain.cpp general.cpp warp.cpp
            shearwarp.cpp)
target_include_directories(ivie_shearwarp PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_shearwarp PUBLIC ivie_core ivie_volume ivie_sample Threads::Threads)
# The compositing loops are written to vectorise; GCC does that at -O3 (the build's default is -O2).
target_compile_options(ivie_shearwarp PRIVATE $<$<CONFIG:Release>:-O3>)
