// The method registry: every render method IVIE has, whether it needs OpenGL, what it renders
// (modes, channels, surfaces, clip planes) and how it classifies by default, in one table; the
// one place a request a method cannot render is refused. protocol, renderer/autoselect (its
// factory), the server and the tools read it; no renderer is linked, so protocol needs no GL.
// Depends on: renderer/core (render parameters, errors), renderer/sample (the GL model's limits,
// sharp scenes), renderer/volume.
#pragma once
#include <array>
#include <cstddef>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "renderer/core/render.h"
#include "renderer/sample/glsl.h"

namespace ivie::methods {

enum class Id { slices2d, reference, shearwarp, raycast, slices3d };

// What a method does with render.classification "method_default" in composite mode.
enum class DefaultClassification {
  post_only,                 // the samples alone, whatever render.classification asks
  preintegrated,             // pre-integrated segments (renderer/sample/preintegrate.h)
  preintegrated_when_sharp,  // pre-integrated when sample::sharp_scene(), else post
};

constexpr int kUnbounded = std::numeric_limits<int>::max();
// What one GL program takes (renderer/sample/glsl.h): channels (a texture unit each), clip planes.
constexpr int kGlChannels = sample::glsl::kMaxChannels;
constexpr int kGlPlanes = sample::glsl::kMaxPlanes;

// One method. Every method renders shading and clip.box; the rest is listed.
struct Method {
  Id id;
  std::string_view name;  // render.method
  bool needs_gl;          // renders through a GL context
  bool isosurface;        // render.mode isosurface (crossings along rays)
  int max_channels;       // composite and iso modes
  // Boundary mode (slices2d: the gradient's stack takes one of its 4 resident fields).
  int max_boundary_channels;
  // mip, minip and average (the slice methods keep two channels' values per RGBA target).
  int max_projection_channels;
  int max_surfaces;     // isosurface mode's surfaces
  int max_clip_planes;  // clip.planes
  DefaultClassification classification;
};

// Every method, in the order protocol lists them; kMethods[i].id is Id(i).
inline constexpr std::array<Method, 5> kMethods{{
    {Id::slices2d, "slices2d", true, false, 4, 3, 2, 0, kGlPlanes,
     DefaultClassification::preintegrated_when_sharp},
    {Id::reference, "reference", false, true, kUnbounded, kUnbounded, kUnbounded, kUnbounded,
     kUnbounded, DefaultClassification::post_only},
    {Id::shearwarp, "shearwarp", false, true, kUnbounded, kUnbounded, kUnbounded, kUnbounded,
     kUnbounded, DefaultClassification::preintegrated},
    {Id::raycast, "raycast", true, true, kGlChannels, kGlChannels, kGlChannels, 8, kGlPlanes,
     DefaultClassification::preintegrated_when_sharp},
    {Id::slices3d, "slices3d", true, false, kGlChannels, kGlChannels, 2, 0, kGlPlanes,
     DefaultClassification::post_only},
}};

// The method `id`.
constexpr const Method& get(Id id) { return kMethods[static_cast<std::size_t>(id)]; }
// The method called `name`; null for any other name ("auto" included).
const Method* find(std::string_view name);
// The methods' names in registry order.
std::vector<std::string> names();
// Whether `name` is a method that renders through OpenGL (false for "auto" and unknown names).
bool needs_gl(std::string_view name);

// Throws UserError("unsupported", field, ...) when `method` (after "auto" is resolved) cannot
// render what `p` asks for, the field naming it ("render.mode", "channels", "render.iso",
// "clip.planes"; "render.method" for an unknown method), the message saying which methods can.
// Every caller (the server's pipeline, ivie-render, the benchmarks) checks here before render();
// the renderers only assert what it guarantees.
void require_supported(std::string_view method, const RenderParams& p);
// Whether require_supported() would accept (for "auto", which then picks a method that can).
bool supported(std::string_view method, const RenderParams& p);
// Whether method `id`'s render() can draw `input` with `p`: a field with voxels, a non-empty
// image, boundary mode's gradient of the field's dims, and nothing require_supported() refuses.
// The GL methods assert it on entry (their callers check require_supported() and build the
// input: false is a bug).
bool renderable(Id id, const RenderInput& input, const RenderParams& p);
// The CPU method "auto" takes when its choice cannot render `p`: shearwarp, else reference.
const char* fallback_method(const RenderParams& p);

// Whether `m` pre-integrates the frame of `p` on `input` (composite mode only): as
// render.classification asks, else as its DefaultClassification says.
bool preintegrates(const Method& m, const RenderInput& input, const RenderParams& p);

}  // namespace ivie::methods
