add_library(ivie_volume volume.cpp load.cpp nrrd.cpp tiff.cpp ome_zarr.cpp demo.cpp synthetic.cpp channel_colors.cpp convert.cpp)
target_include_directories(ivie_volume PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_volume PUBLIC ivie_core ivie_zarr glm::glm PRIVATE TIFF::TIFF ZLIB::ZLIB pugixml::pugixml
                      Threads::Threads)
