// The rendering methods the server can run, by the names protocol::known_methods() lists, and
// the render-thread workspace that owns one GL context and makes each method's renderer once.
// Depends on: server/pool (Workspace), renderer/{gl,reference,slices2d,shearwarp}.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "renderer/gl/context.h"
#include "server/pool/pool.h"

namespace ivie::methods {

struct Method {
  std::string name;
  bool needs_gl = false;
  // Makes the renderer; `gl` is the thread's current context (null for CPU methods).
  std::function<std::unique_ptr<Renderer>(gl::Context* gl)> make;
};

// Every method this server build has.
const std::vector<Method>& registry();

// A factory of workspaces that each create a GL context with `backend` on their thread (when
// none can be made, GL methods answer a UserError "no_gl" and CPU methods still work).
pool::WorkspaceFactory workspace_factory(gl::Backend backend = gl::Backend::automatic);

}  // namespace ivie::methods
