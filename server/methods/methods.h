// The render-thread workspace that owns one GL context and makes each method's renderer once
// (the registry's methods, renderer/methods, made by autoselect::make_renderer).
// Depends on: server/pool (Workspace), renderer/gl, renderer/methods, renderer/autoselect.
#pragma once
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "renderer/autoselect/autoselect.h"
#include "renderer/gl/context.h"
#include "server/pool/pool.h"

namespace ivie::methods {

// A factory of workspaces that each create a GL context with `backend` on their thread (when
// none can be made, GL methods answer a UserError "no_gl" and CPU methods still work) and keep
// their renderers' textures within `gl_budget` bytes each (0: unbounded), beyond what the
// last frame drew. "auto" is `calibration`'s choice (shared by all the workspaces; none: one of
// the factory's own, started by the first frame that asks for auto).
pool::WorkspaceFactory workspace_factory(
    gl::Backend backend = gl::Backend::automatic, std::size_t gl_budget = 0,
    std::shared_ptr<autoselect::BackgroundCalibration> calibration = nullptr);

}  // namespace ivie::methods
