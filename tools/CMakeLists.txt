# Thin command-line programs.
add_library(ivie_cli cli.cpp)
target_include_directories(ivie_cli PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_cli PUBLIC ivie_core nlohmann_json::nlohmann_json)
add_executable(ivie-render ivie-render.cpp)
target_link_libraries(ivie-render PRIVATE ivie_protocol ivie_reference ivie_slices2d ivie_gl ivie_imageio ivie_filters ivie_volume ivie_cli ivie_autoselect ivie_methods ivie_server_store ivie_orthoview)
add_executable(ivie-filter ivie-filter.cpp)
target_link_libraries(ivie-filter PRIVATE ivie_filters ivie_volume ivie_cli)
# ivie-convert: TIFF, NRRD and raw files into OME-Zarr v0.5 pyramids (renderer/volume/convert.h).
add_executable(ivie-convert ivie-convert.cpp)
target_link_libraries(ivie-convert PRIVATE ivie_volume ivie_cli)
# ivie-load: concurrent users of a server (tools/load is its library, tested in tests/tools).
add_library(ivie_load load/load.cpp)
target_include_directories(ivie_load PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_load PUBLIC ivie_core nlohmann_json::nlohmann_json PkgConfig::HTTPLIB Threads::Threads)
add_executable(ivie-load ivie-load.cpp)
target_link_libraries(ivie-load PRIVATE ivie_load ivie_cli)
# Orbit movies for ivie-render: frame cameras, numbered image series or ffmpeg videos.
add_library(ivie_movie movie/movie.cpp)
target_include_directories(ivie_movie PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_movie PUBLIC ivie_protocol ivie_imageio)
target_link_libraries(ivie-render PRIVATE ivie_movie ivie_overlay ivie_display ivie_target)
