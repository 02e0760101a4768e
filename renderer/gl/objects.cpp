// Shader compilation and linking with their logs, GL error checks, RGBA8 readback.
// Depends on: renderer/gl/api.h, renderer/core (Image).
#include "renderer/gl/objects.h"

#include <chrono>
#include <cstdio>
#include <vector>

namespace ivie::gl {

namespace {

template <auto GetIv, auto GetLog>
std::string info_log(const Api& gl, GLuint id) {
  GLint length = 0;
  (gl.*GetIv)(id, GL_INFO_LOG_LENGTH, &length);
  std::vector<GLchar> log(static_cast<std::size_t>(length > 0 ? length : 1), '\0');
  (gl.*GetLog)(id, static_cast<GLsizei>(log.size()), nullptr, log.data());
  return log.data();
}

}  // namespace

Shader compile_shader(const Api& gl, GLenum type, std::string_view source, std::string_view name) {
  Shader shader = Shader::create(gl, type);
  const GLchar* text = source.data();
  const auto length = static_cast<GLint>(source.size());
  gl.ShaderSource(shader.id(), 1, &text, &length);
  gl.CompileShader(shader.id());
  GLint ok = GL_FALSE;
  gl.GetShaderiv(shader.id(), GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE)
    throw ShaderError(std::string(name) + ": " +
                      (type == GL_VERTEX_SHADER ? "vertex" : "fragment") +
                      " shader does not compile:\n" +
                      info_log<&Api::GetShaderiv, &Api::GetShaderInfoLog>(gl, shader.id()));
  return shader;
}

Program link_program(const Api& gl, const Shader& vertex, const Shader& fragment,
                     std::string_view name) {
  Program program = Program::create(gl);
  gl.AttachShader(program.id(), vertex.id());
  gl.AttachShader(program.id(), fragment.id());
  gl.BindFragDataLocation(program.id(), 0, "out_color");
  gl.LinkProgram(program.id());
  // Detached, the shaders can be deleted with their wrappers while the program lives on.
  gl.DetachShader(program.id(), vertex.id());
  gl.DetachShader(program.id(), fragment.id());
  GLint ok = GL_FALSE;
  gl.GetProgramiv(program.id(), GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE)
    throw ShaderError(std::string(name) + ": program does not link:\n" +
                      info_log<&Api::GetProgramiv, &Api::GetProgramInfoLog>(gl, program.id()));
  return program;
}

Program make_program(const Api& gl, std::string_view vertex_source,
                     std::string_view fragment_source, std::string_view name) {
  const Shader vs = compile_shader(gl, GL_VERTEX_SHADER, vertex_source, name);
  const Shader fs = compile_shader(gl, GL_FRAGMENT_SHADER, fragment_source, name);
  return link_program(gl, vs, fs, name);
}

double read_rgba8(const Api& gl, int width, int height, Image& image, const char* where) {
  image = Image(width, height);
  const auto start = std::chrono::steady_clock::now();
  gl.PixelStorei(GL_PACK_ALIGNMENT, 4);
  gl.ReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, image.rgba.data());
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  check_error(gl, where);
  return ms;
}

void check_error(const Api& gl, const char* where) {
  const GLenum e = gl.GetError();
  if (e == GL_NO_ERROR) return;
  while (gl.GetError() != GL_NO_ERROR) {
  }
  char code[16];
  std::snprintf(code, sizeof code, "0x%04x", e);
  throw std::runtime_error(std::string(where) + ": GL error " + code +
                           (e == GL_OUT_OF_MEMORY ? " (out of memory)" : ""));
}

}  // namespace ivie::gl
