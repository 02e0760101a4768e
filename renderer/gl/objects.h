// Move-only RAII wrappers of GL objects (texture, framebuffer, renderbuffer, buffer, vertex array,
// shader, program) and shader compilation. Depends on: renderer/gl/api.h.
#pragma once
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include "renderer/core/image.h"
#include "renderer/gl/api.h"

namespace ivie::gl {

// A shader that does not compile or a program that does not link; what() holds the driver's log.
class ShaderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One GL object name and the table that deletes it. Kind supplies make(api, args...) and
// destroy(api, id). An empty object (id 0) is made without GL and destroys nothing.
template <class Kind>
class Object {
 public:
  Object() = default;
  // Generates a new object on the current context.
  template <class... Args>
  static Object create(const Api& gl, Args... args) {
    return Object(gl, Kind::make(gl, args...));
  }
  // Takes ownership of an existing id (0 gives an empty object).
  static Object adopt(const Api& gl, GLuint id) { return Object(gl, id); }

  Object(Object&& o) noexcept : gl_(std::exchange(o.gl_, nullptr)), id_(std::exchange(o.id_, 0)) {}
  Object& operator=(Object&& o) noexcept {
    if (this != &o) {
      reset();
      gl_ = std::exchange(o.gl_, nullptr);
      id_ = std::exchange(o.id_, 0);
    }
    return *this;
  }
  Object(const Object&) = delete;
  Object& operator=(const Object&) = delete;
  ~Object() { reset(); }

  // The GL name, 0 when empty.
  GLuint id() const { return id_; }
  explicit operator bool() const { return id_ != 0; }
  // Gives up ownership without deleting: the caller now owns the returned id.
  GLuint release() {
    gl_ = nullptr;
    return std::exchange(id_, 0);
  }
  // Deletes the object now (its context must be current) and leaves this empty.
  void reset() {
    if (id_ != 0) Kind::destroy(*gl_, id_);
    gl_ = nullptr;
    id_ = 0;
  }

 private:
  Object(const Api& gl, GLuint id) : gl_(id ? &gl : nullptr), id_(id) {}
  const Api* gl_ = nullptr;
  GLuint id_ = 0;
};

namespace detail {
// Kinds whose names come from glGen*/glDelete* in batches of one.
template <auto Member>
GLuint generate(const Api& gl) {
  GLuint id = 0;
  (gl.*Member)(1, &id);
  return id;
}
template <auto Member>
void remove(const Api& gl, GLuint id) {
  (gl.*Member)(1, &id);
}
template <auto Gen, auto Delete>
struct GenKind {
  static GLuint make(const Api& gl) { return generate<Gen>(gl); }
  static void destroy(const Api& gl, GLuint id) { remove<Delete>(gl, id); }
};
struct ShaderKind {
  static GLuint make(const Api& gl, GLenum type) { return gl.CreateShader(type); }
  static void destroy(const Api& gl, GLuint id) { gl.DeleteShader(id); }
};
struct ProgramKind {
  static GLuint make(const Api& gl) { return gl.CreateProgram(); }
  static void destroy(const Api& gl, GLuint id) { gl.DeleteProgram(id); }
};
}  // namespace detail

using Texture = Object<detail::GenKind<&Api::GenTextures, &Api::DeleteTextures>>;
using Framebuffer = Object<detail::GenKind<&Api::GenFramebuffers, &Api::DeleteFramebuffers>>;
using Renderbuffer = Object<detail::GenKind<&Api::GenRenderbuffers, &Api::DeleteRenderbuffers>>;
using Buffer = Object<detail::GenKind<&Api::GenBuffers, &Api::DeleteBuffers>>;
using VertexArray = Object<detail::GenKind<&Api::GenVertexArrays, &Api::DeleteVertexArrays>>;
using Shader = Object<detail::ShaderKind>;
using Program = Object<detail::ProgramKind>;

// A vertex shader drawing one triangle that covers the viewport (glDrawArrays of 3 vertices, no
// attributes): the full-screen passes' vertex stage.
inline constexpr const char* kFullscreenVertex = R"(#version 330 core
// One triangle that covers the viewport.
void main() {
  vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
  gl_Position = vec4(p, 0.0, 1.0);
}
)";

// Compiles one stage; ShaderError with `name` and the driver's log when it fails.
Shader compile_shader(const Api& gl, GLenum type, std::string_view source, std::string_view name);
// Links a vertex and a fragment stage (fragment output 0 is "out_color"); ShaderError with the
// log when it fails.
Program link_program(const Api& gl, const Shader& vertex, const Shader& fragment,
                     std::string_view name);
// compile_shader twice, then link_program.
Program make_program(const Api& gl, std::string_view vertex_source,
                     std::string_view fragment_source, std::string_view name);

// Throws std::runtime_error naming `where` if the context has a pending GL error (out of
// memory, typically, for a too large image); clears it.
void check_error(const Api& gl, const char* where);

// Reads the bound framebuffer's width x height RGBA8 pixels into a new `image` (rows as stored:
// renderers draw their last pass flipped so row 0 is the top), unbinds the framebuffer and
// check_error()s; returns the milliseconds the read took.
double read_rgba8(const Api& gl, int width, int height, Image& image, const char* where);

}  // namespace ivie::gl
