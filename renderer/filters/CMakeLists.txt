# The transfer-function chain: operators, their cached volume/slice/point evaluation, the
# boundary histogram. -O3 because the operators' inner loops rely on auto-vectorisation.
add_library(ivie_filters chain.cpp ops.cpp kernels.cpp parallel.cpp evaluator.cpp point_evaluator.cpp boundary.cpp export.cpp scratch.cpp)
target_include_directories(ivie_filters PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_filters PUBLIC ivie_core ivie_volume nlohmann_json::nlohmann_json Threads::Threads
                      PRIVATE TIFF::TIFF)
target_compile_options(ivie_filters PRIVATE -O3)
