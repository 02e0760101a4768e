# The render server (ivie-server): one library per module folder, a thin main.
add_library(ivie_server_store store/store.cpp)
target_include_directories(ivie_server_store PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_server_store PUBLIC ivie_volume ivie_core)

# Tokens, roles, session cookies, constant-time compare (docs/security.md).
add_library(ivie_server_auth auth/auth.cpp)
target_include_directories(ivie_server_auth PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_server_auth PUBLIC ivie_core)

add_library(ivie_server_session session/session.cpp)
target_link_libraries(ivie_server_session PUBLIC ivie_protocol ivie_volume PRIVATE ivie_server_auth)

add_library(ivie_server_frames frames/frames.cpp)
target_include_directories(ivie_server_frames PUBLIC ${IVIE_SOURCE_ROOT})

add_library(ivie_server_adaptive adaptive/adaptive.cpp)
target_include_directories(ivie_server_adaptive PUBLIC ${IVIE_SOURCE_ROOT})

add_library(ivie_server_metrics metrics/metrics.cpp)
target_include_directories(ivie_server_metrics PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_server_metrics PRIVATE prometheus-cpp::core)

add_library(ivie_server_pool pool/pool.cpp)
target_link_libraries(ivie_server_pool PUBLIC ivie_server_frames ivie_core Threads::Threads)

# Progressive stills: the refined stills in flight, each session's last still time.
add_library(ivie_server_progressive progressive/progressive.cpp)
target_link_libraries(ivie_server_progressive PUBLIC ivie_server_pool)

add_library(ivie_server_pipeline pipeline/pipeline.cpp pipeline/slice.cpp)
target_link_libraries(ivie_server_pipeline PUBLIC ivie_server_session ivie_server_pool ivie_server_frames
                      ivie_server_adaptive ivie_server_metrics ivie_protocol ivie_filters ivie_autoselect
                      ivie_target PRIVATE ivie_imageio ivie_reference ivie_overlay ivie_orthoview ivie_methods)

add_library(ivie_server_methods methods/methods.cpp)
target_link_libraries(ivie_server_methods PUBLIC ivie_server_pool ivie_gl PRIVATE ivie_autoselect ivie_methods
                      ivie_reference)

add_library(ivie_server_upload upload/upload.cpp)
target_include_directories(ivie_server_upload PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_server_upload PUBLIC ivie_core PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
                      Threads::Threads)

add_library(ivie_server_net net/connections.cpp)
target_include_directories(ivie_server_net PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_server_net PUBLIC Threads::Threads ${CMAKE_DL_LIBS})

# What the process holds as the system and malloc see it; giving freed memory back.
add_library(ivie_server_memory memory/memory.cpp)
target_include_directories(ivie_server_memory PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_server_memory PRIVATE ivie_filters)

add_library(ivie_server_http http/errors.cpp http/query.cpp http/answers.cpp http/gate.cpp
            http/app.cpp http/routes_service.cpp http/routes_volumes.cpp http/routes_sessions.cpp
            http/routes_frames.cpp http/routes_explore.cpp http/flags.cpp)
target_link_libraries(ivie_server_http PUBLIC ivie_server_store ivie_server_session ivie_server_pipeline
                      ivie_server_pool ivie_server_progressive ivie_server_net ivie_server_upload ivie_server_auth ivie_server_memory ivie_display ivie_autoselect PkgConfig::HTTPLIB nlohmann_json::nlohmann_json Threads::Threads)

add_executable(ivie-server main.cpp)
target_link_libraries(ivie-server PRIVATE ivie_server_http ivie_server_methods ivie_filters)
target_compile_definitions(ivie-server PRIVATE IVIE_SOURCE_ROOT="${IVIE_SOURCE_ROOT}")

# Session ids that carry their owner and the balancer's routing key (docs/deploy.md).
add_library(ivie_server_affinity affinity/affinity.cpp)
target_include_directories(ivie_server_affinity PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_server_affinity PUBLIC ivie_core)
target_link_libraries(ivie_server_http PUBLIC ivie_server_affinity)

# protocol/openapi.yaml compiled in, served at /api/v1/openapi.yaml (cmake re-runs when it changes).
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${IVIE_SOURCE_ROOT}/protocol/openapi.yaml)
file(READ ${IVIE_SOURCE_ROOT}/protocol/openapi.yaml IVIE_OPENAPI_YAML)
configure_file(apidoc/openapi.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/apidoc/openapi.cpp @ONLY)
add_library(ivie_server_apidoc ${CMAKE_CURRENT_BINARY_DIR}/apidoc/openapi.cpp)
target_include_directories(ivie_server_apidoc PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_server_http PUBLIC ivie_server_apidoc)
