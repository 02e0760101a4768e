// Method registry and the GL workspace of a render thread.
// Depends on: renderer/{gl,reference,slices2d,shearwarp,raycast}.
#include "server/methods/methods.h"

#include <map>
#include <optional>

#include "renderer/core/errors.h"
#include "renderer/raycast/raycast.h"
#include "renderer/reference/reference.h"
#include "renderer/shearwarp/shearwarp.h"
#include "renderer/slices2d/slices2d.h"

namespace ivie::methods {

const std::vector<Method>& registry() {
  static const std::vector<Method> methods = {
      // One CPU thread per render thread would starve nothing, but the reference is the
      // slow ground truth: let it use every core when asked.
      {"slices2d", true, [](gl::Context* gl) { return std::make_unique<Slices2dRenderer>(*gl); }},
      {"reference", false, [](gl::Context*) { return std::make_unique<ReferenceRenderer>(0); }},
      {"raycast", true, [](gl::Context* gl) { return std::make_unique<RaycastRenderer>(*gl); }},
      {"shearwarp", false, [](gl::Context*) { return std::make_unique<ShearWarpRenderer>(); }},
  };
  return methods;
}

namespace {

class GlWorkspace : public pool::Workspace {
 public:
  explicit GlWorkspace(gl::Backend backend) {
    try {
      context_.emplace(gl::Context::create(backend));
    } catch (const UserError& e) {
      gl_error_ = e.what();
    }
  }
  ~GlWorkspace() override {
    renderers_.clear();  // GL objects go before their context
  }

  Renderer& renderer(const std::string& name) override {
    if (auto it = renderers_.find(name); it != renderers_.end()) return *it->second;
    for (const auto& m : registry()) {
      if (m.name != name) continue;
      if (m.needs_gl && !context_)
        throw UserError("no_gl", "render.method",
                        "render.method: " + name + " needs OpenGL: " + gl_error_);
      return *(renderers_[name] = m.make(context_ ? &*context_ : nullptr));
    }
    throw UserError("unsupported", "render.method",
                    "render.method: " + name + " is not built into this server");
  }

  std::string device() const override {
    return context_ ? context_->renderer() : "CPU (no GL: " + gl_error_ + ")";
  }

 private:
  std::optional<gl::Context> context_;
  std::string gl_error_;
  std::map<std::string, std::unique_ptr<Renderer>> renderers_;
};

}  // namespace

pool::WorkspaceFactory workspace_factory(gl::Backend backend) {
  return [backend] { return std::make_unique<GlWorkspace>(backend); };
}

}  // namespace ivie::methods
