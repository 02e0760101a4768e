// Scene JSON: parse, validate (every error names its field), merge and serialise.
// Depends on: nlohmann-json, renderer/core, renderer/filters.
#include "protocol/scene.h"

#include <cmath>
#include <set>

#include "renderer/core/errors.h"
#include "renderer/methods/methods.h"

namespace ivie::protocol {

using nlohmann::json;

namespace {

// One JSON object being read: knows its path, checks types and ranges, rejects unknown keys.
class ObjectReader {
 public:
  ObjectReader(const json& j, std::string path) : j_(j), path_(std::move(path)) {
    if (!j_.is_object()) throw field_error(path_, "must be an object");
  }
  ~ObjectReader() = default;

  std::string field(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }
  bool has(const std::string& key) const { return j_.contains(key); }
  const json& at(const std::string& key) const { return j_.at(key); }

  void allow(std::initializer_list<const char*> keys) const {
    std::set<std::string> ok(keys.begin(), keys.end());
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!ok.count(it.key())) throw field_error(field(it.key()), "unknown key");
  }

  void number(const std::string& key, double& out, double lo, double hi,
              bool open_lo = false) const {
    if (!has(key)) return;
    const json& v = j_.at(key);
    if (!v.is_number()) throw field_error(field(key), "must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi || (open_lo && x == lo))
      throw field_error(field(key), "must be in " + std::string(open_lo ? "(" : "[") + fmt(lo) +
                                        ", " + fmt(hi) + "]");
    out = x;
  }

  void integer(const std::string& key, int& out, int lo, int hi) const {
    if (!has(key)) return;
    const json& v = j_.at(key);
    if (!v.is_number_integer() &&
        !(v.is_number_float() && std::floor(v.get<double>()) == v.get<double>()))
      throw field_error(field(key), "must be an integer");
    const double x = v.get<double>();
    if (x < lo || x > hi)
      throw field_error(field(key), "must be in [" + fmt(lo) + ", " + fmt(hi) + "]");
    out = static_cast<int>(x);
  }

  void boolean(const std::string& key, bool& out) const {
    if (!has(key)) return;
    if (!j_.at(key).is_boolean()) throw field_error(field(key), "must be true or false");
    out = j_.at(key).get<bool>();
  }

  void string(const std::string& key, std::string& out) const {
    if (!has(key)) return;
    if (!j_.at(key).is_string()) throw field_error(field(key), "must be a string");
    out = j_.at(key).get<std::string>();
  }

  template <class E>
  void choice(const std::string& key, E& out,
              std::initializer_list<std::pair<const char*, E>> opts) const {
    if (!has(key)) return;
    std::string s;
    string(key, s);
    std::string names;
    for (const auto& [name, value] : opts) {
      if (s == name) {
        out = value;
        return;
      }
      names += (names.empty() ? "" : ", ") + std::string(name);
    }
    throw field_error(field(key), "must be one of " + names);
  }

  void vec3(const std::string& key, glm::dvec3& out, double lo, double hi) const {
    if (!has(key)) return;
    const json& v = j_.at(key);
    if (!v.is_array() || v.size() != 3)
      throw field_error(field(key), "must be an array of 3 numbers");
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number())
        throw field_error(field(key) + "[" + std::to_string(i) + "]", "must be a number");
      const double x = v[i].get<double>();
      if (!std::isfinite(x) || x < lo || x > hi)
        throw field_error(field(key) + "[" + std::to_string(i) + "]",
                          "must be in [" + fmt(lo) + ", " + fmt(hi) + "]");
      out[i] = x;
    }
  }

  static std::string fmt(double x) {
    if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
    json j = x;
    if (x == std::floor(x) && std::abs(x) < 1e15) j = static_cast<long long>(x);
    return j.dump();
  }

 private:
  const json& j_;
  std::string path_;
};

constexpr double kInf = HUGE_VAL;
constexpr double kBig = 1e30;

// An array of exactly n finite numbers in [-kBig, kBig] at `field`.
std::vector<double> read_numbers(const json& j, const std::string& field, std::size_t n) {
  if (!j.is_array() || j.size() != n)
    throw field_error(field, "must be an array of " + std::to_string(n) + " numbers");
  std::vector<double> out;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string fi = field + "[" + std::to_string(i) + "]";
    if (!j[i].is_number()) throw field_error(fi, "must be a number");
    const double x = j[i].get<double>();
    if (!std::isfinite(x) || std::abs(x) > kBig) throw field_error(fi, "must be a finite number");
    out.push_back(x);
  }
  return out;
}

void read_volume(const json& j, VolumeSpec& v) {
  ObjectReader r(j, "volume");
  r.allow({"path", "channel", "time", "spacing"});
  const std::string before = v.path;
  r.string("path", v.path);
  // A spacing given for one file means nothing for another: it goes unless given again.
  if (v.path != before) v.spacing.reset();
  if (v.path.empty()) throw field_error("volume.path", "must not be empty");
  // The operating system would open what comes before a NUL: "a.tif\0x" is not a file name.
  if (v.path.find('\0') != std::string::npos)
    throw field_error("volume.path", "must not contain a NUL byte");
  r.integer("channel", v.channel, 0, 1023);
  r.integer("time", v.time, 0, 1000000);
  if (r.has("spacing")) {
    // null: the file's spacing again.
    const json& sp = r.at("spacing");
    if (sp.is_null()) {
      v.spacing.reset();
    } else {
      const auto s = read_numbers(sp, "volume.spacing", 3);
      for (std::size_t a = 0; a < 3; ++a)
        if (!(s[a] > 0))
          throw field_error("volume.spacing[" + std::to_string(a) + "]",
                            "must be more than 0 (a voxel size in the volume's unit, e.g. µm)");
      v.spacing = std::array<double, 3>{s[0], s[1], s[2]};
    }
  }
}

void read_camera(const json& j, CameraSpec& c) {
  ObjectReader r(j, "camera");
  const bool explicit_cam = r.has("eye") || r.has("center") || r.has("up");
  const bool orbit_cam = r.has("azimuth_deg") || r.has("elevation_deg") || r.has("zoom");
  if (explicit_cam && orbit_cam)
    throw field_error("camera",
                      "give either eye/center/up or azimuth_deg/elevation_deg/zoom, not both");
  r.allow({"azimuth_deg", "elevation_deg", "zoom", "projection", "eye", "center", "up", "fov_y_deg",
           "parallel_scale"});
  r.choice("projection", c.projection,
           {{"perspective", Projection::perspective}, {"orthographic", Projection::orthographic}});
  if (explicit_cam) {
    if (c.orbit && !(r.has("eye") && r.has("center") && r.has("up")))
      throw field_error("camera", "an explicit camera needs eye, center and up");
    c.orbit = false;
    r.vec3("eye", c.eye, -kBig, kBig);
    r.vec3("center", c.center, -kBig, kBig);
    r.vec3("up", c.up, -kBig, kBig);
    if (glm::length(c.center - c.eye) <= 0)
      throw field_error("camera.center", "must differ from eye");
    if (glm::length(glm::cross(c.center - c.eye, c.up)) <=
        1e-12 * glm::length(c.center - c.eye) * glm::length(c.up))
      throw field_error("camera.up", "must not be parallel to the view direction");
  } else if (orbit_cam) {
    c.orbit = true;
  }
  if (c.orbit && (r.has("fov_y_deg") || r.has("parallel_scale")))
    throw field_error(r.has("fov_y_deg") ? "camera.fov_y_deg" : "camera.parallel_scale",
                      "an orbit camera derives it from zoom");
  r.number("azimuth_deg", c.azimuth_deg, -1e6, 1e6);
  r.number("elevation_deg", c.elevation_deg, -90, 90);
  r.number("zoom", c.zoom, 1e-3, 1e4, true);
  r.number("fov_y_deg", c.fov_y_deg, 0, 179, true);
  r.number("parallel_scale", c.parallel_scale, 0, kBig, true);
  if (!c.orbit && c.projection == Projection::orthographic && c.parallel_scale <= 0)
    throw field_error("camera.parallel_scale", "an explicit orthographic camera needs it (> 0)");
}

void read_colormap(const json& j, ColorMap& m, const std::string& f = "transfer.colormap") {
  if (!j.is_array() || j.empty())
    throw field_error(f, "must be a non-empty array of [value, r, g, b, a]");
  ColorMap out;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string fi = f + "[" + std::to_string(i) + "]";
    if (!j[i].is_array() || j[i].size() != 5) throw field_error(fi, "must be [value, r, g, b, a]");
    std::array<double, 5> p{};
    for (int k = 0; k < 5; ++k) {
      if (!j[i][k].is_number())
        throw field_error(fi + "[" + std::to_string(k) + "]", "must be a number");
      p[k] = j[i][k].get<double>();
      if (!std::isfinite(p[k]))
        throw field_error(fi + "[" + std::to_string(k) + "]", "must be finite");
      if (k > 0 && (p[k] < 0 || p[k] > 1))
        throw field_error(fi + "[" + std::to_string(k) + "]", "must be in [0, 1]");
    }
    if (!out.points.empty() && p[0] < out.points.back()[0])
      throw field_error(fi + "[0]", "values must not decrease");
    out.points.push_back(p);
  }
  m = std::move(out);
}

void read_transfer(const json& j, Scene& s) {
  ObjectReader r(j, "transfer");
  r.allow({"chain", "colormap"});
  if (r.has("chain")) s.chain = filters::parse_chain(r.at("chain"), "transfer.chain");
  if (r.has("colormap")) read_colormap(r.at("colormap"), s.colormap);
}

void read_render(const json& j, RenderSpec& rs) {
  ObjectReader r(j, "render");
  r.allow({"method", "slices", "step", "target_db", "mode", "classification", "background", "iso",
           "boundary", "shading"});
  if (r.has("method")) {
    std::string m;
    r.string("method", m);
    const auto& known = known_methods();
    if (std::find(known.begin(), known.end(), m) == known.end()) {
      std::string names;
      for (const auto& k : known) names += (names.empty() ? "" : ", ") + k;
      throw field_error("render.method", "must be one of " + names);
    }
    rs.method = m;
  }
  r.integer("slices", rs.slices, 0, 16384);
  r.number("step", rs.step, 0, 64);
  r.number("target_db", rs.target_db, 20, 80);
  r.choice("mode", rs.mode,
           {{"composite", Mode::composite},
            {"mip", Mode::mip},
            {"iso", Mode::iso},
            {"boundary", Mode::boundary},
            {"minip", Mode::minip},
            {"average", Mode::average},
            {"isosurface", Mode::isosurface}});
  r.choice("classification", rs.classification,
           {{"preintegrated", Classification::preintegrated}, {"post", Classification::post}});
  r.vec3("background", rs.background, 0, 1);
  if (r.has("iso") && r.at("iso").is_array()) {
    // The surfaces of isosurface mode; this form replaces the band's.
    const json& a = r.at("iso");
    if (a.size() > 16) throw field_error("render.iso", "must have at most 16 surfaces");
    std::vector<IsoSurface> surfaces;
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::string fi = "render.iso[" + std::to_string(i) + "]";
      ObjectReader rs_i(a[i], fi);
      rs_i.allow({"value", "color", "opacity"});
      if (!rs_i.has("value")) throw field_error(fi + ".value", "is required");
      IsoSurface surface;
      rs_i.number("value", surface.value, -kBig, kBig);
      rs_i.vec3("color", surface.color, 0, 1);
      rs_i.number("opacity", surface.opacity, 0, 1);
      surfaces.push_back(surface);
    }
    rs.surfaces = std::move(surfaces);
    rs.iso = {};
  } else if (r.has("iso")) {
    rs.surfaces.clear();
    ObjectReader ri(r.at("iso"), "render.iso");
    ri.allow({"values", "width"});
    if (ri.has("values")) {
      const json& v = ri.at("values");
      if (!v.is_array() || v.size() > 64)
        throw field_error("render.iso.values", "must be an array of at most 64 numbers");
      rs.iso.values.clear();
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
          throw field_error("render.iso.values[" + std::to_string(i) + "]",
                            "must be a finite number");
        rs.iso.values.push_back(v[i].get<double>());
      }
    }
    ri.number("width", rs.iso.width, 0, kBig);
  }
  if (r.has("boundary")) {
    ObjectReader rb(r.at("boundary"), "render.boundary");
    rb.allow({"threshold", "scale"});
    rb.number("threshold", rs.boundary.threshold, 0, kBig);
    rb.number("scale", rs.boundary.scale, 0, kBig);
  }
  if (r.has("shading")) {
    // null switches shading off; an object switches it on (keys not given keep their values).
    if (r.at("shading").is_null()) {
      rs.shading = {};
    } else {
      ObjectReader rsh(r.at("shading"), "render.shading");
      rsh.allow({"ambient", "diffuse", "specular", "shininess"});
      Shading sh = rs.shading;
      sh.enabled = true;
      rsh.number("ambient", sh.ambient, 0, 1);
      rsh.number("diffuse", sh.diffuse, 0, 1);
      rsh.number("specular", sh.specular, 0, 1);
      rsh.number("shininess", sh.shininess, 0, 1000);
      rs.shading = sh;
    }
  }
}

// The colour of the n-th channel by default: green, magenta, cyan, yellow, red, blue, grey.
glm::dvec3 default_channel_color(std::size_t n) {
  static const glm::dvec3 colors[] = {{0, 1, 0}, {1, 0, 1}, {0, 1, 1}, {1, 1, 0},
                                      {1, 0, 0}, {0, 0, 1}, {1, 1, 1}};
  return colors[std::min(n, std::size(colors) - 1)];
}

// `channels`: an array of the same length as the current one merges entry by entry (a PATCH may
// change one channel's colour map with [{}, {"colormap": ...}]); any other length replaces it,
// new entries starting from channel = their index and a ramp in their default colour.
void read_channels(const json& j, std::vector<ChannelSpec>& channels) {
  if (!j.is_array() || j.size() > 16)
    throw field_error("channels", "must be an array of at most 16 channel objects");
  std::vector<ChannelSpec> out = channels;
  if (out.size() != j.size()) {
    out.clear();
    for (std::size_t i = 0; i < j.size(); ++i) {
      ChannelSpec c;
      c.channel = static_cast<int>(i);
      const glm::dvec3 col = default_channel_color(i);
      c.colormap.points = {{0, col.r, col.g, col.b, 0}, {255, col.r, col.g, col.b, 0.2}};
      out.push_back(c);
    }
  }
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string f = "channels[" + std::to_string(i) + "]";
    ObjectReader r(j[i], f);
    r.allow({"channel", "colormap", "chain", "visible"});
    r.integer("channel", out[i].channel, 0, 1023);
    if (r.has("colormap")) read_colormap(r.at("colormap"), out[i].colormap, f + ".colormap");
    if (r.has("chain")) out[i].chain = filters::parse_chain(r.at("chain"), f + ".chain");
    r.boolean("visible", out[i].visible);
  }
  channels = std::move(out);
}

void read_clip(const json& j, Clip& clip) {
  ObjectReader r(j, "clip");
  r.allow({"box", "planes"});
  if (r.has("box")) {
    // null removes the box.
    const json& b = r.at("box");
    if (b.is_null()) {
      clip.box.reset();
    } else {
      if (!b.is_array() || b.size() != 2)
        throw field_error("clip.box", "must be [[xmin, ymin, zmin], [xmax, ymax, zmax]]");
      const auto lo = read_numbers(b[0], "clip.box[0]", 3),
                 hi = read_numbers(b[1], "clip.box[1]", 3);
      Box box;
      for (int a = 0; a < 3; ++a) {
        const auto ua = static_cast<std::size_t>(a);
        if (hi[ua] < lo[ua])
          throw field_error("clip.box[1][" + std::to_string(a) + "]",
                            "must not be below the min corner");
        box.lo[a] = lo[ua], box.hi[a] = hi[ua];
      }
      clip.box = box;
    }
  }
  if (r.has("planes")) {
    const json& p = r.at("planes");
    if (!p.is_array() || p.size() > 32)
      throw field_error("clip.planes", "must be an array of at most 32 [a, b, c, d]");
    std::vector<glm::dvec4> planes;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const std::string fi = "clip.planes[" + std::to_string(i) + "]";
      const auto v = read_numbers(p[i], fi, 4);
      if (v[0] == 0 && v[1] == 0 && v[2] == 0)
        throw field_error(fi, "the normal (a, b, c) must not be zero");
      planes.emplace_back(v[0], v[1], v[2], v[3]);
    }
    clip.planes = std::move(planes);
  }
}

void read_image(const json& j, ImageSpec& im) {
  ObjectReader r(j, "image");
  r.allow({"width", "height", "format", "quality", "subsampling", "scale_bar", "axes", "box"});
  r.boolean("scale_bar", im.scale_bar);
  r.boolean("axes", im.axes);
  r.boolean("box", im.box);
  r.integer("width", im.width, 1, 4096);
  r.integer("height", im.height, 1, 4096);
  r.choice("format", im.format, {{"jpeg", ImageFormat::jpeg}, {"png", ImageFormat::png}});
  r.integer("quality", im.quality, 1, 100);
  if (r.has("subsampling")) {
    std::string s;
    r.string("subsampling", s);
    if (s != "444" && s != "422" && s != "420" && s != "gray")
      throw field_error("image.subsampling", "must be one of 444, 422, 420, gray");
    im.subsampling = s;
  }
}

void apply(const json& j, Scene& s) {
  ObjectReader r(j, "");
  r.allow({"volume", "camera", "transfer", "render", "image", "channels", "clip"});
  if (r.has("volume")) read_volume(r.at("volume"), s.volume);
  if (r.has("camera")) read_camera(r.at("camera"), s.camera);
  if (r.has("transfer")) read_transfer(r.at("transfer"), s);
  if (r.has("render")) read_render(r.at("render"), s.render);
  if (r.has("image")) read_image(r.at("image"), s.image);
  if (r.has("channels")) read_channels(r.at("channels"), s.channels);
  if (r.has("clip")) read_clip(r.at("clip"), s.clip);
}

json colormap_json(const ColorMap& m) {
  json cmap = json::array();
  for (const auto& p : m.points) cmap.push_back(p);
  return cmap;
}

const char* projection_name(Projection p) {
  return p == Projection::perspective ? "perspective" : "orthographic";
}

}  // namespace

const std::vector<std::string>& known_methods() {
  static const std::vector<std::string> known = [] {
    std::vector<std::string> names = methods::names();
    names.emplace_back("auto");
    return names;
  }();
  return known;
}

Camera CameraSpec::resolve(const Box& box) const {
  if (orbit) return orbit_camera(box, azimuth_deg, elevation_deg, zoom, projection);
  Camera c;
  c.eye = eye;
  c.center = center;
  c.up = up;
  c.projection = projection;
  c.fov_y_deg = fov_y_deg;
  c.parallel_scale = parallel_scale;
  return c;
}

Scene default_scene() {
  Scene s;
  s.colormap.points = {{0, 0, 0, 0, 0}, {255, 1, 1, 1, 0.2}};
  return s;
}

Scene parse_scene(const json& j) {
  Scene s = default_scene();
  apply(j, s);
  return s;
}

Scene merge_scene(const Scene& base, const json& patch) {
  Scene s = base;
  if (patch.is_object() && patch.contains("camera") && patch["camera"].is_object()) {
    // Switching between orbit and explicit cameras starts that camera afresh.
    const json& c = patch["camera"];
    const bool to_explicit = c.contains("eye") || c.contains("center") || c.contains("up");
    const bool to_orbit =
        c.contains("azimuth_deg") || c.contains("elevation_deg") || c.contains("zoom");
    if ((to_explicit && s.camera.orbit) || (to_orbit && !s.camera.orbit)) {
      const Projection p = s.camera.projection;
      s.camera = CameraSpec{};
      s.camera.projection = p;
    }
  }
  apply(patch, s);
  return s;
}

json to_json(const Scene& s) {
  json j;
  j["volume"] = {{"path", s.volume.path}, {"channel", s.volume.channel}, {"time", s.volume.time}};
  if (s.volume.spacing) j["volume"]["spacing"] = *s.volume.spacing;
  json cam;
  cam["projection"] = projection_name(s.camera.projection);
  if (s.camera.orbit) {
    cam["azimuth_deg"] = s.camera.azimuth_deg;
    cam["elevation_deg"] = s.camera.elevation_deg;
    cam["zoom"] = s.camera.zoom;
  } else {
    cam["eye"] = {s.camera.eye.x, s.camera.eye.y, s.camera.eye.z};
    cam["center"] = {s.camera.center.x, s.camera.center.y, s.camera.center.z};
    cam["up"] = {s.camera.up.x, s.camera.up.y, s.camera.up.z};
    if (s.camera.projection == Projection::perspective)
      cam["fov_y_deg"] = s.camera.fov_y_deg;
    else
      cam["parallel_scale"] = s.camera.parallel_scale;
  }
  j["camera"] = cam;
  j["transfer"] = {{"chain", filters::to_json(s.chain)}, {"colormap", colormap_json(s.colormap)}};
  const auto& r = s.render;
  j["render"] = {{"method", r.method},
                 {"slices", r.slices},
                 {"step", r.step},
                 {"target_db", r.target_db},
                 {"mode", to_string(r.mode)},
                 {"background", {r.background.x, r.background.y, r.background.z}},
                 {"iso", {{"values", r.iso.values}, {"width", r.iso.width}}},
                 {"boundary", {{"threshold", r.boundary.threshold}, {"scale", r.boundary.scale}}}};
  if (!r.surfaces.empty()) {
    json surfaces = json::array();
    for (const IsoSurface& i : r.surfaces)
      surfaces.push_back({{"value", i.value},
                          {"color", {i.color.r, i.color.g, i.color.b}},
                          {"opacity", i.opacity}});
    j["render"]["iso"] = surfaces;
  }
  if (r.classification != Classification::method_default)
    j["render"]["classification"] =
        r.classification == Classification::preintegrated ? "preintegrated" : "post";
  if (r.shading.enabled)
    j["render"]["shading"] = {{"ambient", r.shading.ambient},
                              {"diffuse", r.shading.diffuse},
                              {"specular", r.shading.specular},
                              {"shininess", r.shading.shininess}};
  json channels = json::array();
  for (const ChannelSpec& c : s.channels)
    channels.push_back({{"channel", c.channel},
                        {"colormap", colormap_json(c.colormap)},
                        {"chain", filters::to_json(c.chain)},
                        {"visible", c.visible}});
  j["channels"] = channels;
  json clip = {{"box", nullptr}, {"planes", json::array()}};
  if (s.clip.box)
    clip["box"] = {{s.clip.box->lo.x, s.clip.box->lo.y, s.clip.box->lo.z},
                   {s.clip.box->hi.x, s.clip.box->hi.y, s.clip.box->hi.z}};
  for (const glm::dvec4& p : s.clip.planes) clip["planes"].push_back({p.x, p.y, p.z, p.w});
  j["clip"] = clip;
  j["image"] = {{"width", s.image.width},
                {"height", s.image.height},
                {"format", s.image.format == ImageFormat::jpeg ? "jpeg" : "png"},
                {"quality", s.image.quality},
                {"subsampling", s.image.subsampling},
                {"scale_bar", s.image.scale_bar},
                {"axes", s.image.axes},
                {"box", s.image.box}};
  return j;
}

RenderParams render_params(const Scene& s, const Box& box) {
  RenderParams p;
  p.camera = s.camera.resolve(box);
  // The one-channel fields are the first shown channel's, as the callers' field and point map
  // are: a method that draws one channel from them (slices2d's look-up tables, shear-warp's
  // plain loops) then classifies with that channel's map, not the hidden `transfer` map.
  const std::vector<ChannelSpec> shown = shown_channels(s);
  p.colormap = shown.front().colormap;
  p.mode = s.render.mode;
  p.classification = s.render.classification;
  p.slices = s.render.slices;
  p.step = s.render.step;
  p.background = s.render.background;
  p.width = s.image.width;
  p.height = s.image.height;
  p.iso = s.render.iso;
  p.boundary = s.render.boundary;
  p.shading = s.render.shading;
  p.surfaces = s.render.surfaces;
  p.clip = s.clip;
  if (!s.channels.empty())
    for (const ChannelSpec& c : shown) p.channels.push_back({c.colormap, {}});
  return p;
}

std::vector<ChannelSpec> shown_channels(const Scene& s) {
  if (s.channels.empty()) return {{s.volume.channel, s.colormap, s.chain, true}};
  std::vector<ChannelSpec> out;
  for (const ChannelSpec& c : s.channels)
    if (c.visible) out.push_back(c);
  if (out.empty()) {
    out.push_back(s.channels.front());
    out.back().colormap.points = {{0, 0, 0, 0, 0}};
  }
  return out;
}

}  // namespace ivie::protocol
