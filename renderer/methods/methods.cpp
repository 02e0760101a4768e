// The method registry and the one check of what a method renders.
// Depends on: renderer/core, renderer/sample, renderer/volume.
#include "renderer/methods/methods.h"

#include <algorithm>

#include "renderer/core/errors.h"
#include "renderer/sample/sample.h"
#include "renderer/volume/volume.h"

namespace ivie::methods {

namespace {

static_assert(
    [] {
      for (std::size_t i = 0; i < kMethods.size(); ++i)
        if (static_cast<std::size_t>(kMethods[i].id) != i) return false;
      return true;
    }(),
    "methods::kMethods: entry i must be Id(i)");

// What `p` asks of a method that `m` cannot render: {field, what, m's limit (0: none)};
// empty field when it can.
struct Refusal {
  std::string field, what;
  int most = 0;
};

Refusal refusal(const Method& m, const RenderParams& p) {
  const int channels = static_cast<int>(std::max<std::size_t>(p.channels.size(), 1));
  const std::string mode = to_string(p.mode);
  if (p.mode == Mode::isosurface && !m.isosurface) return {"render.mode", "mode isosurface"};
  const int most = sample::is_projection(p.mode) ? m.max_projection_channels
                   : p.mode == Mode::boundary    ? m.max_boundary_channels
                                                 : m.max_channels;
  if (channels > most)
    return {"channels", std::to_string(channels) + " channels in mode " + mode, most};
  const auto surfaces = static_cast<int>(p.surfaces.size());
  if (p.mode == Mode::isosurface && surfaces > m.max_surfaces)
    return {"render.iso", std::to_string(surfaces) + " surfaces", m.max_surfaces};
  const auto planes = static_cast<int>(p.clip.planes.size());
  if (planes > m.max_clip_planes)
    return {"clip.planes", std::to_string(planes) + " clip planes", m.max_clip_planes};
  return {};
}

}  // namespace

const Method* find(std::string_view name) {
  const auto it = std::find_if(kMethods.begin(), kMethods.end(),
                               [&](const Method& m) { return m.name == name; });
  return it == kMethods.end() ? nullptr : &*it;
}

std::vector<std::string> names() {
  std::vector<std::string> out;
  for (const Method& m : kMethods) out.emplace_back(m.name);
  return out;
}

bool needs_gl(std::string_view name) {
  const Method* m = find(name);
  return m && m->needs_gl;
}

void require_supported(std::string_view method, const RenderParams& p) {
  const Method* m = find(method);
  if (!m)
    throw UserError("unsupported", "render.method",
                    "render.method: " + std::string(method) + " is not a render method");
  const Refusal r = refusal(*m, p);
  if (r.field.empty()) return;
  std::vector<std::string_view> others;
  for (const Method& o : kMethods)
    if (refusal(o, p).field.empty()) others.push_back(o.name);
  std::string can;
  for (std::size_t i = 0; i < others.size(); ++i)
    can += (i == 0 ? "" : i + 1 == others.size() ? " or " : ", ") + std::string(others[i]);
  throw UserError("unsupported", r.field,
                  r.field + ": " + std::string(m->name) + " does not render " + r.what +
                      (r.most > 0 ? " (at most " + std::to_string(r.most) + ")" : "") +
                      "; render.method " + can +
                      " does (docs/methods.md lists what each method renders)");
}

bool supported(std::string_view method, const RenderParams& p) {
  const Method* m = find(method);
  return m && refusal(*m, p).field.empty();
}

bool renderable(Id id, const RenderInput& input, const RenderParams& p) {
  const Field* f = input.field.get();
  return f && f->voxel_count() > 0 && p.width > 0 && p.height > 0 &&
         (p.mode != Mode::boundary || (input.gradient && input.gradient->dims == f->dims)) &&
         refusal(get(id), p).field.empty();
}

const char* fallback_method(const RenderParams& p) {
  return supported("shearwarp", p) ? "shearwarp" : "reference";
}

bool preintegrates(const Method& m, const RenderInput& input, const RenderParams& p) {
  if (p.mode != Mode::composite || m.classification == DefaultClassification::post_only ||
      p.classification == Classification::post)
    return false;
  if (p.classification == Classification::preintegrated) return true;
  switch (m.classification) {
    case DefaultClassification::post_only:
      return false;
    case DefaultClassification::preintegrated:
      return true;
    case DefaultClassification::preintegrated_when_sharp:
      return sample::sharp_scene(input, p);
  }
  return false;
}

}  // namespace ivie::methods
