// Loads the GL function table through a backend's GetProcAddress. Depends on: GL/glcorearb.h.
#include "renderer/gl/api.h"

namespace ivie::gl {

const char* load_api(Api& api, void* (*get_proc)(const char* name)) {
  const char* missing = nullptr;
#define IVIE_GL_LOAD(type, name)                           \
  api.name = reinterpret_cast<type>(get_proc("gl" #name)); \
  if (!api.name && !missing) missing = "gl" #name;
  IVIE_GL_FUNCTIONS(IVIE_GL_LOAD)
#undef IVIE_GL_LOAD
  return missing;
}

}  // namespace ivie::gl
