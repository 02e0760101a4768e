add_library(ivie_filters chain.cpp)
target_include_directories(ivie_filters PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_filters PUBLIC ivie_core ivie_volume nlohmann_json::nlohmann_json Threads::Threads)
