// The GL workspace of a render thread: one context, each method's renderer made once.
// Depends on: renderer/gl, renderer/methods (the registry), renderer/autoselect (the factory,
// "auto").
#include "server/methods/methods.h"

#include <map>
#include <optional>

#include "renderer/autoselect/autoselect.h"
#include "renderer/core/errors.h"
#include "renderer/methods/methods.h"
#include "renderer/reference/reference.h"

namespace ivie::methods {

namespace {

class GlWorkspace : public pool::Workspace {
 public:
  GlWorkspace(gl::Backend backend, std::size_t gl_budget,
              std::shared_ptr<autoselect::BackgroundCalibration> calibration)
      : gl_budget_(gl_budget), calibration_(std::move(calibration)) {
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
    if (methods::needs_gl(name) && !context_)
      throw UserError("no_gl", "render.method",
                      "render.method: " + name + " needs OpenGL: " + gl_error_);
    std::unique_ptr<Renderer> made =
        autoselect::make_renderer(name, context_ ? &*context_ : nullptr);
    if (!made)
      throw UserError("unsupported", "render.method",
                      "render.method: " + name + " is not built into this server");
    return *(renderers_[name] = std::move(made));
  }
  const ReferenceRenderer* reference() override {
    return &dynamic_cast<const ReferenceRenderer&>(renderer("reference"));
  }

  // The calibrated choice (measured once per machine on the calibration's own thread and cached
  // on disk); the provisional one until then.
  pool::AutoChoice resolve_auto(bool motion) override {
    // ready() first: a choice made as the calibration completes is then counted as provisional
    // (a frame cached under the older key), never a provisional frame under the calibrated key.
    const bool calibrated = calibration_->ready();
    const autoselect::Setting s = calibration_->setting(motion, context_.has_value());
    return {s.method, s.slice_factor, calibrated};
  }

  // Each renderer gets an equal part of the share; what the last frame drew always stays.
  void trim() override {
    if (gl_budget_ == 0 || renderers_.empty() || resident_bytes() <= gl_budget_) return;
    for (auto& [name, r] : renderers_) r->trim(gl_budget_ / renderers_.size());
  }

  std::size_t resident_bytes() const override {
    std::size_t n = 0;
    for (const auto& [name, r] : renderers_) n += r->resident_bytes();
    return n;
  }

  std::string device() const override {
    return context_ ? context_->renderer() : "CPU (no GL: " + gl_error_ + ")";
  }

 private:
  std::size_t gl_budget_;  // bytes its renderers may keep; 0: no bound
  std::shared_ptr<autoselect::BackgroundCalibration> calibration_;
  std::optional<gl::Context> context_;
  std::string gl_error_;
  std::map<std::string, std::unique_ptr<Renderer>> renderers_;
};

}  // namespace

pool::WorkspaceFactory workspace_factory(
    gl::Backend backend, std::size_t gl_budget,
    std::shared_ptr<autoselect::BackgroundCalibration> calibration) {
  if (!calibration) calibration = std::make_shared<autoselect::BackgroundCalibration>(backend);
  return [backend, gl_budget, calibration] {
    return std::make_unique<GlWorkspace>(backend, gl_budget, calibration);
  };
}

}  // namespace ivie::methods
