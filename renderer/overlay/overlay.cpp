// Scale bar, axes triad and box outline drawn over a rendered frame.
// Depends on: renderer/core (camera, image), renderer/overlay/font, GLM.
#include "renderer/overlay/overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "renderer/overlay/font.h"

namespace ivie::overlay {

namespace {

using RGB = std::array<std::uint8_t, 3>;

// The camera's orthonormal frame, as CameraRays builds it.
struct Frame {
  glm::dvec3 forward, right, up;
  double half_h;  // perspective: tan(fov/2); orthographic: parallel_scale
};

Frame frame_of(const Camera& c) {
  Frame f;
  f.forward = glm::normalize(c.center - c.eye);
  f.right = glm::normalize(glm::cross(f.forward, c.up));
  f.up = glm::cross(f.right, f.forward);
  f.half_h = c.projection == Projection::perspective
                 ? std::tan(0.5 * c.fov_y_deg * std::numbers::pi / 180.0)
                 : c.parallel_scale;
  return f;
}

// Pixels covered by lines, blended once each (overlapping strokes do not darken). Keeps the
// covered pixels' indices, not an image-sized map: strokes cover a few thousand pixels of a frame.
class Mask {
 public:
  Mask(int w, int h) : w_(w), h_(h) {}

  // Every pixel whose centre lies within t/2 of `c` in x and y.
  void stamp(glm::dvec2 c, double t) {
    const int x0 = std::max(static_cast<int>(std::ceil(c.x - 0.5 * t - 0.5)), 0);
    const int x1 = std::min(static_cast<int>(std::floor(c.x + 0.5 * t - 0.5)), w_ - 1);
    const int y0 = std::max(static_cast<int>(std::ceil(c.y - 0.5 * t - 0.5)), 0);
    const int y1 = std::min(static_cast<int>(std::floor(c.y + 0.5 * t - 0.5)), h_ - 1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) on_.push_back(static_cast<std::uint32_t>(y * w_ + x));
  }
  // A stroke `t` pixels wide from a to b.
  void segment(glm::dvec2 a, glm::dvec2 b, double t) {
    const double len = glm::length(b - a);
    const int n = std::max(1, static_cast<int>(std::ceil(len * 4)));  // quarter-pixel steps
    for (int i = 0; i <= n; ++i) stamp(a + (b - a) * (static_cast<double>(i) / n), t);
  }
  void blend_into(Image& image, RGB rgb, double alpha) {
    std::sort(on_.begin(), on_.end());
    on_.erase(std::unique(on_.begin(), on_.end()), on_.end());
    for (const std::uint32_t i : on_) {
      std::uint8_t* p = image.rgba.data() + std::size_t{i} * 4;
      for (std::size_t k = 0; k < 3; ++k)
        p[k] = static_cast<std::uint8_t>(std::lround((1 - alpha) * p[k] + alpha * rgb[k]));
    }
  }

 private:
  int w_, h_;
  std::vector<std::uint32_t> on_;
};

void fill_rect(Image& image, int x0, int y0, int x1, int y1, RGB rgb) {
  for (int y = std::max(y0, 0); y < std::min(y1, image.height); ++y)
    for (int x = std::max(x0, 0); x < std::min(x1, image.width); ++x)
      std::copy(rgb.begin(), rgb.end(), image.pixel(x, y));
}

void draw_scale_bar(Image& image, const Camera& camera, const Box& box, const std::string& unit,
                    const Layout& l) {
  const ScaleBar bar = scale_bar(camera, image.width, image.height, box, unit);
  if (!(bar.pixels >= 1)) return;
  const int n = static_cast<int>(std::lround(bar.pixels));
  const int thick = 2 * l.scale;
  const int x1 = image.width - l.margin, x0 = x1 - n;
  const int y1 = image.height - l.margin, y0 = y1 - thick;
  fill_rect(image, x0 - 1, y0 - 1, x1 + 1, y1 + 1, {0, 0, 0});  // outline: reads on white too
  fill_rect(image, x0, y0, x1, y1, {255, 255, 255});
  const int tw = text_width(bar.label, l.scale);
  const int tx = std::min(x0 + (n - tw) / 2, image.width - l.margin - tw);
  draw_text(image, tx, y0 - 3 * l.scale - text_height(l.scale), bar.label, {255, 255, 255},
            l.scale);
}

void draw_axes(Image& image, const Camera& camera, const Layout& l) {
  const Frame f = frame_of(camera);
  struct Arrow {
    int axis;
    glm::dvec2 dir;  // screen direction (y down), length = the axis's projected length (<= 1)
    double depth;
  };
  std::vector<Arrow> arrows;
  for (int a = 0; a < 3; ++a) {
    glm::dvec3 e(0.0);
    e[a] = 1;
    arrows.push_back({a, {glm::dot(e, f.right), -glm::dot(e, f.up)}, glm::dot(e, f.forward)});
  }
  // Farthest first, so the arrow pointing at the viewer is drawn on top.
  std::sort(arrows.begin(), arrows.end(),
            [](const Arrow& a, const Arrow& b) { return a.depth > b.depth; });
  const double t = l.scale;
  for (const Arrow& a : arrows) {
    const RGB rgb = {kAxisColors[a.axis][0], kAxisColors[a.axis][1], kAxisColors[a.axis][2]};
    const glm::dvec2 o = l.triad_origin, tip = o + l.arrow * a.dir;
    // The head: two strokes back from the tip at +-25 degrees, a quarter of the projected length.
    const double len = glm::length(a.dir) * l.arrow;
    std::vector<std::pair<glm::dvec2, glm::dvec2>> strokes = {{o, tip}};
    if (len > 2 * t) {
      const glm::dvec2 back = -glm::normalize(a.dir) * (0.28 * len);
      const double c = std::cos(0.44), s = std::sin(0.44);
      strokes.push_back({tip, tip + glm::dvec2(c * back.x - s * back.y, s * back.x + c * back.y)});
      strokes.push_back({tip, tip + glm::dvec2(c * back.x + s * back.y, -s * back.x + c * back.y)});
    }
    Mask outline(image.width, image.height), stroke(image.width, image.height);
    for (const auto& [p, q] : strokes) {
      outline.segment(p, q, t + 2);
      stroke.segment(p, q, t);
    }
    outline.blend_into(image, {0, 0, 0}, 1.0);
    stroke.blend_into(image, rgb, 1.0);
    // The label just beyond the tip (on the origin for an axis pointing straight at the viewer).
    const std::string name(1, "xyz"[a.axis]);
    const double gap = 0.9 * text_height(l.scale);
    const glm::dvec2 at = len > 1e-9 ? tip + glm::normalize(a.dir) * gap : o;
    draw_text(image, static_cast<int>(std::lround(at.x - 0.5 * text_width(name, l.scale))),
              static_cast<int>(std::lround(at.y - 0.5 * text_height(l.scale))), name, rgb, l.scale);
  }
}

void draw_box(Image& image, const Camera& camera, const Box& box, const Layout& l) {
  Mask mask(image.width, image.height);
  auto corner = [&](int i) {
    return glm::dvec3(i & 1 ? box.hi.x : box.lo.x, i & 2 ? box.hi.y : box.lo.y,
                      i & 4 ? box.hi.z : box.lo.z);
  };
  for (int i = 0; i < 8; ++i)
    for (int bit = 1; bit < 8; bit <<= 1) {
      if (i & bit) continue;  // each edge once, from its lower corner
      const auto a = project(camera, image.width, image.height, corner(i));
      const auto b = project(camera, image.width, image.height, corner(i | bit));
      if (a && b) mask.segment(a->pixel, b->pixel, std::max(1.0, 0.5 * l.scale));
    }
  mask.blend_into(image, {220, 220, 220}, 0.6);  // half-transparent: the data shows through
}

}  // namespace

std::optional<Projected> project(const Camera& camera, int width, int height, const glm::dvec3& p) {
  const Frame f = frame_of(camera);
  const glm::dvec3 q = p - camera.eye;
  const double z = glm::dot(q, f.forward);
  double u = glm::dot(q, f.right), v = glm::dot(q, f.up);
  if (camera.projection == Projection::perspective) {
    if (!(z > 1e-12 * std::max(glm::length(q), 1e-300))) return std::nullopt;
    u /= z;
    v /= z;
  }
  const double half_w = f.half_h * width / height;
  return Projected{{0.5 * (u / half_w + 1) * width, 0.5 * (1 - v / f.half_h) * height}, z};
}

double world_per_pixel(const Camera& camera, int height, const Box& box) {
  const Frame f = frame_of(camera);
  if (camera.projection == Projection::orthographic) return 2 * f.half_h / height;
  // A centre behind the eye has no scale: the eye's distance to it stands in.
  const double z = glm::dot(box.center() - camera.eye, f.forward);
  const double depth = z > 0 ? z : glm::length(box.center() - camera.eye);
  return 2 * depth * f.half_h / height;
}

std::string length_label(double length, const std::string& unit) {
  // 1, 2 or 5 times 10^k: below 1, exactly -k decimals show it; at or above 1 it is an integer.
  const int decimals = length >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(length) - 1e-9));
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, length);
  return unit.empty() ? std::string(buf) : std::string(buf) + " " + unit;
}

ScaleBar scale_bar(const Camera& camera, int width, int height, const Box& box,
                   const std::string& unit) {
  ScaleBar bar;
  const double wpp = world_per_pixel(camera, height, box);
  const double longest = 0.25 * width * wpp;
  if (!(longest > 0) || !std::isfinite(longest)) return bar;
  const double base = std::pow(10.0, std::floor(std::log10(longest)));
  for (const double m : {5.0, 2.0, 1.0})
    if (m * base <= longest * (1 + 1e-12)) {
      bar.length = m * base;
      break;
    }
  bar.pixels = bar.length / wpp;
  bar.label = length_label(bar.length, unit);
  return bar;
}

Layout layout(int width, int height) {
  const int small = std::min(width, height);
  Layout l;
  l.scale = std::max(1, static_cast<int>(std::lround(small / 256.0)));
  l.margin = std::max(4, static_cast<int>(std::lround(0.04 * small)));
  l.arrow = 0.09 * small;
  // Room for an arrow and its label in every direction.
  const double reach = l.arrow + 1.5 * text_height(l.scale);
  l.triad_origin = {l.margin + reach, height - l.margin - reach};
  return l;
}

void draw(Image& image, const Camera& camera, const Box& box, const std::string& unit,
          const Options& options) {
  if (image.width <= 0 || image.height <= 0) return;
  const Layout l = layout(image.width, image.height);
  if (options.box) draw_box(image, camera, box, l);
  if (options.scale_bar) draw_scale_bar(image, camera, box, unit, l);
  if (options.axes) draw_axes(image, camera, l);
}

}  // namespace ivie::overlay
