# The render server (ivie-server): one library per module folder, a thin main.
add_library(ivie_server_store store/store.cpp)
target_include_directories(ivie_server_store PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_server_store PUBLIC ivie_volume ivie_core)

add_library(ivie_server_session session/session.cpp)
target_link_libraries(ivie_server_session PUBLIC ivie_protocol ivie_volume)

add_library(ivie_server_frames frames/frames.cpp)
target_include_directories(ivie_server_frames PUBLIC ${IVIE_SOURCE_ROOT})

add_library(ivie_server_adaptive adaptive/adaptive.cpp)
target_include_directories(ivie_server_adaptive PUBLIC ${IVIE_SOURCE_ROOT})

add_library(ivie_server_metrics metrics/metrics.cpp)
target_include_directories(ivie_server_metrics PUBLIC ${IVIE_SOURCE_ROOT})

add_library(ivie_server_pool pool/pool.cpp)
target_link_libraries(ivie_server_pool PUBLIC ivie_server_frames ivie_core Threads::Threads)

add_library(ivie_server_pipeline pipeline/pipeline.cpp)
target_link_libraries(ivie_server_pipeline PUBLIC ivie_server_session ivie_server_pool ivie_server_frames
                      ivie_server_adaptive ivie_server_metrics ivie_protocol ivie_filters
                      PRIVATE ivie_imageio ivie_reference)

add_library(ivie_server_methods methods/methods.cpp)
target_link_libraries(ivie_server_methods PUBLIC ivie_server_pool ivie_gl PRIVATE ivie_autoselect)

add_library(ivie_server_upload upload/upload.cpp)
target_include_directories(ivie_server_upload PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_server_upload PUBLIC ivie_core PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
                      Threads::Threads)

add_library(ivie_server_http http/errors.cpp http/app.cpp http/flags.cpp)
target_link_libraries(ivie_server_http PUBLIC ivie_server_store ivie_server_session ivie_server_pipeline
                      ivie_server_pool ivie_server_upload PkgConfig::HTTPLIB nlohmann_json::nlohmann_json Threads::Threads)

add_executable(ivie-server main.cpp)
target_link_libraries(ivie-server PRIVATE ivie_server_http ivie_server_methods ivie_filters)
target_compile_definitions(ivie-server PRIVATE IVIE_SOURCE_ROOT="${IVIE_SOURCE_ROOT}")
