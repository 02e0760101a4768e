# Headless OpenGL: contexts (EGL device, EGL surfaceless, OSMesa), the function table, RAII objects,
# frames drawn in pieces that can stop, volume textures and the GL side of the shared sample model (sample_binding).
# libEGL (glvnd) is linked; libOSMesa is opened at run time and no libGL/libOpenGL is linked, so
# every GL call goes through the table the backend's GetProcAddress filled.
add_library(ivie_gl api.cpp context.cpp objects.cpp pieces.cpp volume_texture.cpp sample_binding.cpp)
target_include_directories(ivie_gl PUBLIC ${IVIE_SOURCE_ROOT})
target_link_libraries(ivie_gl PUBLIC ivie_core ivie_sample PRIVATE OpenGL::EGL ${CMAKE_DL_LIBS})
