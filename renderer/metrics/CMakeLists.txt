# Image comparison metrics (RMSE, PSNR, SSIM, max error).
add_library(ivie_metrics metrics.cpp)
target_include_directories(ivie_metrics PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_metrics PUBLIC ivie_core)
