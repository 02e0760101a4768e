// A headless OpenGL 3.3+ core context (no default framebuffer: render to FBOs) through the EGL
// device platform, EGL surfaceless or OSMesa. Depends on: renderer/gl/api.h,
// renderer/core/errors.h.
#pragma once
#include <memory>
#include <string>

#include "renderer/gl/api.h"

namespace ivie::gl {

enum class Backend { automatic, egl_device, egl_surfaceless, osmesa };

// "auto", "egl_device", "egl_surfaceless", "osmesa".
const char* to_string(Backend b);
// Parses the names to_string() gives; anything else is a UserError on field "gl".
Backend parse_backend(const std::string& name);

// Move-only. Created current on the calling thread; GL objects made with it belong to the thread
// that has it current, and must be destroyed before it.
class Context {
 public:
  // Makes a context with `backend`; automatic tries egl_device (a real GPU: software devices
  // are skipped), then egl_surfaceless (Mesa llvmpipe), then osmesa. Throws UserError with code
  // "no_gl" naming every reason when none works.
  static Context create(Backend backend = Backend::automatic);

  Context(Context&&) noexcept;
  Context& operator=(Context&&) noexcept;
  ~Context();

  // Makes this context current on the calling thread (a thread may switch between contexts;
  // a context is current on at most one thread at a time).
  void make_current();
  // Unbinds this context from the calling thread if it is current there, so another thread
  // can make it current.
  void release_current();

  // The backend that made it (never automatic), GL_RENDERER and GL_VERSION.
  Backend backend() const;
  const std::string& renderer() const;
  const std::string& version() const;
  // The function table; valid as long as the context lives, moves included.
  const Api& gl() const;

  struct Impl;

 private:
  explicit Context(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ivie::gl
