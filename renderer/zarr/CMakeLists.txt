# OME-Zarr stores: metadata, codecs and box reads (renderer/volume turns them into volumes), and
# the writer of OME-Zarr v0.5 pyramids (ivie-convert).
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(BLOSC REQUIRED IMPORTED_TARGET blosc)
add_library(ivie_zarr zarr.cpp codecs.cpp writer.cpp)
target_include_directories(ivie_zarr PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_zarr PUBLIC ivie_core
                      PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB PkgConfig::ZSTD PkgConfig::BLOSC
                              Threads::Threads)
