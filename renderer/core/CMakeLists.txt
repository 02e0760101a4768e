add_library(ivie_core camera.cpp colormap.cpp render.cpp)
target_include_directories(ivie_core PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_core PUBLIC glm::glm)
