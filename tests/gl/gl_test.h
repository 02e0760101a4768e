// Test helper: a GL context of a given backend, or the test skips with the reason.
// Depends on: renderer/gl, GoogleTest.
#pragma once
#include <gtest/gtest.h>

#include <optional>
#include <string>

#include "renderer/core/errors.h"
#include "renderer/gl/context.h"

namespace ivie::gl::test {

// The context, or nullopt with `why` set to the UserError's message.
inline std::optional<Context> try_context(Backend backend, std::string& why) {
  try {
    return Context::create(backend);
  } catch (const UserError& e) {
    why = e.what();
    return std::nullopt;
  }
}

}  // namespace ivie::gl::test

// Declares `gl::Context& var` made with `backend`, or skips the test (GTEST_SKIP must be
// in the test body itself, hence a macro).
#define IVIE_GL_CONTEXT_OR_SKIP(var, backend)                                 \
  std::string var##_why;                                                      \
  auto var##_opt = ::ivie::gl::test::try_context(backend, var##_why);         \
  if (!var##_opt) GTEST_SKIP() << "no GL context can be made: " << var##_why; \
  ::ivie::gl::Context& var = *var##_opt
