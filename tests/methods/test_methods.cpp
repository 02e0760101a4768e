// The method registry: names, GL need, the one refusal (its code, field and message), the default
// classification, and that protocol and the factory cover exactly its methods.
// Depends on: renderer/methods, renderer/autoselect (the factory), protocol, renderer/reference.
#include <gtest/gtest.h>

#include <optional>
#include <string>

#include "protocol/scene.h"
#include "renderer/autoselect/autoselect.h"
#include "renderer/core/errors.h"
#include "renderer/methods/methods.h"
#include "renderer/volume/synthetic.h"

namespace ivie {
namespace {

// The UserError require_supported() throws for `p`, or none.
std::optional<UserError> refusal(const std::string& method, const RenderParams& p) {
  try {
    methods::require_supported(method, p);
  } catch (const UserError& e) {
    EXPECT_EQ(e.code(), "unsupported");
    EXPECT_EQ(std::string(e.what()).rfind(e.field() + ": " + method + " does not render ", 0), 0u)
        << e.what();
    EXPECT_FALSE(methods::supported(method, p));
    return e;
  }
  EXPECT_TRUE(methods::supported(method, p));
  return std::nullopt;
}

RenderParams with_channels(int n, Mode mode) {
  RenderParams p;
  p.mode = mode;
  p.channels.resize(static_cast<std::size_t>(n));
  return p;
}

TEST(Methods, NamesGlAndProtocolComeFromTheRegistry) {
  EXPECT_EQ(methods::names(), (std::vector<std::string>{"slices2d", "reference", "shearwarp",
                                                        "raycast", "slices3d"}));
  std::vector<std::string> known = methods::names();
  known.emplace_back("auto");
  EXPECT_EQ(protocol::known_methods(), known);
  for (const char* gl : {"slices2d", "raycast", "slices3d"}) EXPECT_TRUE(methods::needs_gl(gl));
  for (const char* cpu : {"reference", "shearwarp", "auto", "nonsense"})
    EXPECT_FALSE(methods::needs_gl(cpu)) << cpu;
  EXPECT_EQ(methods::find("auto"), nullptr);
  EXPECT_EQ(&methods::get(methods::Id::raycast), methods::find("raycast"));
}

TEST(Methods, TheFactoryMakesEveryMethodThatRunsWithoutGl) {
  for (const methods::Method& m : methods::kMethods) {
    const auto r = autoselect::make_renderer(std::string(m.name), nullptr);
    if (m.needs_gl) {
      EXPECT_EQ(r, nullptr) << m.name;  // no context given
      continue;
    }
    ASSERT_NE(r, nullptr) << m.name;
    EXPECT_EQ(r->method(), m.name);
  }
  EXPECT_EQ(autoselect::make_renderer("auto", nullptr), nullptr);
}

TEST(Methods, OneRefusalNamesTheFieldAndTheMethodsThatCan) {
  RenderParams iso;
  iso.mode = Mode::isosurface;
  iso.surfaces = {{100, {1, 1, 1}, 1}};
  for (const char* m : {"slices2d", "slices3d"}) {
    const auto e = refusal(m, iso);
    ASSERT_TRUE(e) << m;
    EXPECT_EQ(e->field(), "render.mode");
    EXPECT_NE(std::string(e->what()).find("; render.method reference, shearwarp or raycast does"),
              std::string::npos)
        << e->what();
  }
  for (const char* m : {"reference", "shearwarp", "raycast"}) EXPECT_FALSE(refusal(m, iso)) << m;

  // Channels: each mode family's own limit.
  EXPECT_FALSE(refusal("slices2d", with_channels(4, Mode::composite)));
  EXPECT_EQ(refusal("slices2d", with_channels(5, Mode::composite))->field(), "channels");
  EXPECT_FALSE(refusal("slices2d", with_channels(3, Mode::boundary)));
  EXPECT_EQ(refusal("slices2d", with_channels(4, Mode::boundary))->field(), "channels");
  for (const char* m : {"slices2d", "slices3d"}) {
    EXPECT_FALSE(refusal(m, with_channels(2, Mode::minip))) << m;
    const auto e = refusal(m, with_channels(3, Mode::mip));
    ASSERT_TRUE(e) << m;
    EXPECT_EQ(e->field(), "channels");
    EXPECT_NE(std::string(e->what()).find("3 channels in mode mip (at most 2)"), std::string::npos)
        << e->what();
  }
  EXPECT_FALSE(refusal("raycast", with_channels(methods::kGlChannels, Mode::composite)));
  EXPECT_EQ(refusal("raycast", with_channels(methods::kGlChannels + 1, Mode::composite))->field(),
            "channels");
  EXPECT_FALSE(refusal("shearwarp", with_channels(12, Mode::mip)));

  // Surfaces and clip planes.
  iso.surfaces.resize(9, iso.surfaces.front());
  EXPECT_EQ(refusal("raycast", iso)->field(), "render.iso");
  EXPECT_FALSE(refusal("reference", iso));
  RenderParams clipped;
  clipped.clip.planes.assign(methods::kGlPlanes + 1, glm::dvec4(1, 0, 0, 0));
  for (const char* m : {"slices2d", "slices3d", "raycast"})
    EXPECT_EQ(refusal(m, clipped)->field(), "clip.planes") << m;
  EXPECT_FALSE(refusal("shearwarp", clipped));

  // Unknown names; auto's fallback renders what the choice cannot.
  try {
    methods::require_supported("nonsense", RenderParams{});
    ADD_FAILURE() << "an unknown method accepted";
  } catch (const UserError& e) {
    EXPECT_EQ(e.code(), "unsupported");
    EXPECT_EQ(e.field(), "render.method");
  }
  EXPECT_STREQ(methods::fallback_method(iso), "shearwarp");
  EXPECT_STREQ(methods::fallback_method(with_channels(3, Mode::mip)), "shearwarp");
}

TEST(Methods, RenderableIsWhatTheRenderersAssert) {
  using methods::Id;
  const auto field = binary_skeleton({8, 8, 8});
  const RenderInput in(field);
  RenderParams p;
  p.width = p.height = 16;
  EXPECT_TRUE(methods::renderable(Id::slices3d, in, p));
  EXPECT_FALSE(methods::renderable(Id::slices3d, RenderInput(), p));  // no field
  p.width = 0;
  EXPECT_FALSE(methods::renderable(Id::slices3d, in, p));  // no image
  p.width = 16;
  // Boundary mode needs a gradient of the field's dims.
  p.mode = Mode::boundary;
  EXPECT_FALSE(methods::renderable(Id::raycast, in, p));
  EXPECT_FALSE(methods::renderable(Id::raycast, RenderInput(field, binary_skeleton({8, 8, 4})), p));
  EXPECT_TRUE(methods::renderable(Id::raycast, RenderInput(field, field), p));
  // What require_supported() refuses.
  p.mode = Mode::isosurface;
  EXPECT_FALSE(methods::renderable(Id::slices2d, in, p));
  EXPECT_TRUE(methods::renderable(Id::raycast, in, p));
}

TEST(Methods, DefaultClassificationAsTheRegistrySays) {
  const RenderInput in(binary_skeleton({32, 32, 32}));
  RenderParams p;
  p.colormap = {{{0, 0, 0, 0, 0}, {255, 1, 1, 1, 0.8}}};  // sharp on the skeleton (tests/sample)
  using methods::Id;
  EXPECT_TRUE(methods::preintegrates(methods::get(Id::shearwarp), in, p));
  EXPECT_TRUE(methods::preintegrates(methods::get(Id::raycast), in, p));
  EXPECT_FALSE(methods::preintegrates(methods::get(Id::reference), in, p));
  EXPECT_FALSE(methods::preintegrates(methods::get(Id::slices3d), in, p));
  p.classification = Classification::preintegrated;
  EXPECT_FALSE(methods::preintegrates(methods::get(Id::slices3d), in, p));  // post only
  EXPECT_TRUE(methods::preintegrates(methods::get(Id::slices2d), in, p));
  p.classification = Classification::post;
  EXPECT_FALSE(methods::preintegrates(methods::get(Id::shearwarp), in, p));
  p.classification = Classification::method_default;
  p.colormap = {{{0, 0, 0, 0, 0}, {255, 1, 1, 1, 0.05}}};  // faint: not sharp
  EXPECT_FALSE(methods::preintegrates(methods::get(Id::slices2d), in, p));
  EXPECT_TRUE(methods::preintegrates(methods::get(Id::shearwarp), in, p));
  p.mode = Mode::mip;
  EXPECT_FALSE(methods::preintegrates(methods::get(Id::shearwarp), in, p));
}

}  // namespace
}  // namespace ivie
