# Image encoding and decoding (PNG, JPEG) and image files.
add_library(ivie_imageio imageio.cpp)
target_include_directories(ivie_imageio PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_imageio PUBLIC ivie_core PRIVATE PNG::PNG PkgConfig::TURBOJPEG)
