// Headless contexts: EGL (device platform, Mesa surfaceless) linked through glvnd's libEGL, and
// OSMesa opened at run time. Depends on: libEGL, libdl, renderer/gl/api.h, renderer/core/errors.h.
#include "renderer/gl/context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <dlfcn.h>

#include <cassert>
#include <cstdio>
#include <map>
#include <mutex>
#include <string_view>
#include <vector>

#include "renderer/core/errors.h"

namespace ivie::gl {

struct Context::Impl {
  virtual ~Impl() = default;
  virtual void make_current() = 0;
  virtual void release_current() = 0;
  Backend backend = Backend::automatic;
  std::string renderer, version;
  Api api;
};

namespace {

bool has_extension(const char* list, std::string_view name) {
  if (!list) return false;
  const std::string_view all(list);
  for (std::size_t at = all.find(name); at != std::string_view::npos; at = all.find(name, at + 1)) {
    const bool starts = at == 0 || all[at - 1] == ' ';
    const bool ends = at + name.size() == all.size() || all[at + name.size()] == ' ';
    if (starts && ends) return true;
  }
  return false;
}

// Reads the strings every backend reports and checks the version: 3.3 core is what the
// renderers' shaders need. Returns an empty string on success, else why not.
std::string finish_impl(Context::Impl& impl, void* (*get_proc)(const char*)) {
  if (const char* missing = load_api(impl.api, get_proc))
    return std::string("entry point ") + missing + " not found";
  GLint major = 0, minor = 0;
  impl.api.GetIntegerv(GL_MAJOR_VERSION, &major);
  impl.api.GetIntegerv(GL_MINOR_VERSION, &minor);
  auto str = [&](GLenum name) {
    const GLubyte* s = impl.api.GetString(name);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string();
  };
  impl.renderer = str(GL_RENDERER);
  impl.version = str(GL_VERSION);
  if (major * 10 + minor < 33)
    return "OpenGL " + impl.version + " on " + impl.renderer + " is older than 3.3";
  return {};
}

// ---- EGL -------------------------------------------------------------------------------------

// eglTerminate ends a display for every context on it, and EGL displays are per-process
// singletons: count the contexts per display and terminate with the last one.
class DisplayCount {
 public:
  void add(EGLDisplay d) {
    std::lock_guard lock(mutex_);
    ++count_[d];
  }
  void remove(EGLDisplay d) {
    std::lock_guard lock(mutex_);
    if (--count_[d] == 0) {
      count_.erase(d);
      eglTerminate(d);
    }
  }

 private:
  std::mutex mutex_;
  std::map<EGLDisplay, int> count_;
};

DisplayCount& display_count() {
  static DisplayCount counts;
  return counts;
}

void* egl_proc(const char* name) { return reinterpret_cast<void*>(eglGetProcAddress(name)); }

std::string egl_error(const char* what) {
  char code[16];
  std::snprintf(code, sizeof code, "0x%04x", static_cast<unsigned>(eglGetError()));
  return std::string(what) + " failed (EGL error " + code + ")";
}

class EglImpl final : public Context::Impl {
 public:
  // Takes a display that was just initialised (counted in display_count()).
  explicit EglImpl(EGLDisplay display) : display_(display) {}
  ~EglImpl() override {
    if (context_ != EGL_NO_CONTEXT) {
      release_current();
      eglDestroyContext(display_, context_);
    }
    display_count().remove(display_);
  }
  EglImpl(const EglImpl&) = delete;
  EglImpl& operator=(const EglImpl&) = delete;

  // Makes a 3.3 core context with no surface; an empty string on success, else why not.
  std::string init(Backend backend) {
    this->backend = backend;
    const char* ext = eglQueryString(display_, EGL_EXTENSIONS);
    if (!has_extension(ext, "EGL_KHR_surfaceless_context"))
      return "display lacks EGL_KHR_surfaceless_context";
    if (!eglBindAPI(EGL_OPENGL_API)) return egl_error("eglBindAPI(EGL_OPENGL_API)");
    EGLConfig config = EGL_NO_CONFIG_KHR;
    if (!has_extension(ext, "EGL_KHR_no_config_context")) {
      const EGLint want[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
      EGLint n = 0;
      if (!eglChooseConfig(display_, want, &config, 1, &n) || n < 1)
        return egl_error("eglChooseConfig(OpenGL)");
    }
    const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                              3,
                              EGL_CONTEXT_MINOR_VERSION,
                              3,
                              EGL_CONTEXT_OPENGL_PROFILE_MASK,
                              EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                              EGL_NONE};
    context_ = eglCreateContext(display_, config, EGL_NO_CONTEXT, attribs);
    if (context_ == EGL_NO_CONTEXT) return egl_error("eglCreateContext(OpenGL 3.3 core)");
    if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
      return egl_error("eglMakeCurrent");
    return finish_impl(*this, egl_proc);
  }

  void make_current() override {
    // The bound API is per thread: a thread that never bound OpenGL would look up ES contexts.
    eglBindAPI(EGL_OPENGL_API);
    if (eglGetCurrentContext() == context_) return;
    if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_))
      throw UserError("no_gl", "gl",
                      egl_error("eglMakeCurrent") + ": is the context current on another thread?");
  }

  void release_current() override {
    eglBindAPI(EGL_OPENGL_API);
    if (eglGetCurrentContext() == context_)
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }

 private:
  EGLDisplay display_;
  EGLContext context_ = EGL_NO_CONTEXT;
};

// Initialises a platform display and makes a context on it; null with `why` set on failure.
std::unique_ptr<Context::Impl> egl_on(EGLenum platform, void* native, Backend backend,
                                      std::string& why) {
  auto get_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (!get_display) {
    why = "eglGetPlatformDisplayEXT not found";
    return nullptr;
  }
  EGLDisplay display = get_display(platform, native, nullptr);
  if (display == EGL_NO_DISPLAY) {
    why = egl_error("eglGetPlatformDisplayEXT");
    return nullptr;
  }
  EGLint major = 0, minor = 0;
  if (!eglInitialize(display, &major, &minor)) {
    why = egl_error("eglInitialize");
    return nullptr;
  }
  display_count().add(display);
  auto impl = std::make_unique<EglImpl>(display);
  why = impl->init(backend);
  if (!why.empty()) return nullptr;
  return impl;
}

std::unique_ptr<Context::Impl> try_egl_device(std::string& why) {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!has_extension(client, "EGL_EXT_platform_device") ||
      !(has_extension(client, "EGL_EXT_device_enumeration") ||
        has_extension(client, "EGL_EXT_device_base"))) {
    why = "libEGL lacks EGL_EXT_device_enumeration/EGL_EXT_platform_device";
    return nullptr;
  }
  auto query_devices =
      reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto query_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
      eglGetProcAddress("eglQueryDeviceStringEXT"));
  EGLint n = 0;
  if (!query_devices || !query_string || !query_devices(0, nullptr, &n) || n <= 0) {
    why = "no EGL device found";
    return nullptr;
  }
  std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(n));
  query_devices(n, devices.data(), &n);
  int software = 0;
  std::string reasons;
  for (EGLint i = 0; i < n; ++i) {
    // Mesa lists llvmpipe as a device too; the surfaceless step covers it.
    if (has_extension(query_string(devices[static_cast<std::size_t>(i)], EGL_EXTENSIONS),
                      "EGL_MESA_device_software")) {
      ++software;
      continue;
    }
    std::string device_why;
    if (auto impl = egl_on(EGL_PLATFORM_DEVICE_EXT, devices[static_cast<std::size_t>(i)],
                           Backend::egl_device, device_why))
      return impl;
    reasons += "; device " + std::to_string(i) + ": " + device_why;
  }
  why = std::to_string(n) + " EGL device(s), " + std::to_string(software) +
        " of them software (skipped)" + reasons;
  return nullptr;
}

std::unique_ptr<Context::Impl> try_egl_surfaceless(std::string& why) {
  if (!has_extension(eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS),
                     "EGL_MESA_platform_surfaceless")) {
    why = "libEGL lacks EGL_MESA_platform_surfaceless (is libegl-mesa0 installed?)";
    return nullptr;
  }
  return egl_on(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, Backend::egl_surfaceless, why);
}

// ---- OSMesa ----------------------------------------------------------------------------------

// osmesa.h is not included: it pulls in GL/gl.h, whose prototypes this module deliberately does
// not link (libOSMesa exports its own gl* symbols, which would clash with libGL's). These are
// the values and signatures of Mesa's osmesa.h (stable since OSMesa 11).
using OSMesaContext = struct osmesa_context*;
constexpr int kOsmesaFormat = 0x22, kOsmesaDepthBits = 0x30, kOsmesaStencilBits = 0x31,
              kOsmesaAccumBits = 0x32, kOsmesaProfile = 0x33, kOsmesaCoreProfile = 0x34,
              kOsmesaMajor = 0x36, kOsmesaMinor = 0x37;

struct OsmesaLib {
  OSMesaContext (*create)(const int*, OSMesaContext) = nullptr;
  GLboolean (*make_current)(OSMesaContext, void*, GLenum, GLsizei, GLsizei) = nullptr;
  void (*destroy)(OSMesaContext) = nullptr;
  void (*(*get_proc)(const char*))() = nullptr;
  OSMesaContext (*get_current)() = nullptr;
  std::string error;  // why it could not be opened; empty when it was
};

// Opened once and never closed: Mesa keeps thread-local state and exit handlers that must not
// outlive its code.
const OsmesaLib& osmesa_lib() {
  static const OsmesaLib lib = [] {
    OsmesaLib l;
    void* h = dlopen("libOSMesa.so.8", RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      const char* e = dlerror();
      l.error = std::string("dlopen(libOSMesa.so.8): ") + (e ? e : "unknown error");
      return l;
    }
    auto sym = [&](auto& fn, const char* name) {
      fn = reinterpret_cast<std::remove_reference_t<decltype(fn)>>(dlsym(h, name));
      if (!fn && l.error.empty()) l.error = std::string("libOSMesa.so.8 lacks ") + name;
    };
    sym(l.create, "OSMesaCreateContextAttribs");
    sym(l.make_current, "OSMesaMakeCurrent");
    sym(l.destroy, "OSMesaDestroyContext");
    sym(l.get_proc, "OSMesaGetProcAddress");
    sym(l.get_current, "OSMesaGetCurrentContext");
    return l;
  }();
  return lib;
}

void* osmesa_proc(const char* name) { return reinterpret_cast<void*>(osmesa_lib().get_proc(name)); }

class OsmesaImpl final : public Context::Impl {
 public:
  OsmesaImpl() = default;
  ~OsmesaImpl() override {
    if (!context_) return;
    release_current();
    osmesa_lib().destroy(context_);
  }
  OsmesaImpl(const OsmesaImpl&) = delete;
  OsmesaImpl& operator=(const OsmesaImpl&) = delete;

  std::string init() {
    backend = Backend::osmesa;
    const OsmesaLib& lib = osmesa_lib();
    if (!lib.error.empty()) return lib.error;
    const int attribs[] = {kOsmesaFormat,
                           GL_RGBA,
                           kOsmesaDepthBits,
                           0,
                           kOsmesaStencilBits,
                           0,
                           kOsmesaAccumBits,
                           0,
                           kOsmesaProfile,
                           kOsmesaCoreProfile,
                           kOsmesaMajor,
                           3,
                           kOsmesaMinor,
                           3,
                           0};
    context_ = lib.create(attribs, nullptr);
    if (!context_) return "OSMesaCreateContextAttribs(OpenGL 3.3 core) failed";
    make_current();
    return finish_impl(*this, osmesa_proc);
  }

  void make_current() override {
    if (osmesa_lib().get_current() == context_) return;
    // OSMesa always binds a client colour buffer as the default framebuffer; IVIE renders to
    // FBOs, so one pixel is enough.
    if (!osmesa_lib().make_current(context_, pixel_, GL_UNSIGNED_BYTE, 1, 1))
      throw UserError("no_gl", "gl", "OSMesaMakeCurrent failed");
  }

  void release_current() override {
    if (osmesa_lib().get_current() == context_)
      osmesa_lib().make_current(nullptr, nullptr, 0, 0, 0);
  }

 private:
  OSMesaContext context_ = nullptr;
  unsigned char pixel_[4] = {};
};

std::unique_ptr<Context::Impl> try_osmesa(std::string& why) {
  auto impl = std::make_unique<OsmesaImpl>();
  why = impl->init();
  if (!why.empty()) return nullptr;
  return impl;
}

}  // namespace

const char* to_string(Backend b) {
  switch (b) {
    case Backend::automatic:
      return "auto";
    case Backend::egl_device:
      return "egl_device";
    case Backend::egl_surfaceless:
      return "egl_surfaceless";
    case Backend::osmesa:
      return "osmesa";
  }
  return "?";
}

Backend parse_backend(const std::string& name) {
  for (Backend b :
       {Backend::automatic, Backend::egl_device, Backend::egl_surfaceless, Backend::osmesa})
    if (name == to_string(b)) return b;
  throw field_error(
      "gl", "unknown GL backend \"" + name + "\" (auto, egl_device, egl_surfaceless, osmesa)");
}

Context Context::create(Backend backend) {
  using Try = std::unique_ptr<Impl> (*)(std::string&);
  const std::pair<Backend, Try> order[] = {{Backend::egl_device, try_egl_device},
                                           {Backend::egl_surfaceless, try_egl_surfaceless},
                                           {Backend::osmesa, try_osmesa}};
  std::string reasons;
  for (const auto& [b, attempt] : order) {
    if (backend != Backend::automatic && backend != b) continue;
    std::string why;
    if (auto impl = attempt(why)) return Context(std::move(impl));
    reasons += std::string(reasons.empty() ? "" : "; ") + to_string(b) + ": " + why;
  }
  throw UserError("no_gl", "gl", "no OpenGL 3.3 context could be made (" + reasons + ")");
}

Context::Context(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Context::Context(Context&&) noexcept = default;
Context& Context::operator=(Context&&) noexcept = default;
Context::~Context() = default;

void Context::make_current() {
  assert(impl_ && "gl::Context::make_current(): moved-from context");
  impl_->make_current();
}
void Context::release_current() {
  assert(impl_ && "gl::Context::release_current(): moved-from context");
  impl_->release_current();
}
Backend Context::backend() const {
  assert(impl_ && "gl::Context::backend(): moved-from context");
  return impl_->backend;
}
const std::string& Context::renderer() const {
  assert(impl_ && "gl::Context::renderer(): moved-from context");
  return impl_->renderer;
}
const std::string& Context::version() const {
  assert(impl_ && "gl::Context::version(): moved-from context");
  return impl_->version;
}
const Api& Context::gl() const {
  assert(impl_ && "gl::Context::gl(): moved-from context");
  return impl_->api;
}

}  // namespace ivie::gl
