// ivie-render: renders one scene (CONTRACT.md's scene JSON) to a PNG or JPEG file, or an orbit
// movie of it (--frames), without a server, and prints one JSON line about the render.
// Depends on: protocol, renderer/*, tools/movie.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "protocol/display/defaults.h"
#include "protocol/scene.h"
#include "renderer/autoselect/autoselect.h"
#include "renderer/core/errors.h"
#include "renderer/filters/evaluator.h"
#include "renderer/filters/point_evaluator.h"
#include "renderer/gl/context.h"
#include "renderer/imageio/imageio.h"
#include "renderer/methods/methods.h"
#include "renderer/orthoview/orthoview.h"
#include "renderer/overlay/overlay.h"
#include "renderer/reference/reference.h"
#include "renderer/target/target.h"
#include "renderer/volume/demo.h"
#include "renderer/volume/load.h"
#include "server/store/store.h"
#include "tools/cli.h"
#include "tools/movie/movie.h"

namespace {

using namespace ivie;
using nlohmann::json;

constexpr const char* kUsage =
    "usage: ivie-render --scene scene.json --out out.png|out.jpg\n"
    "                   [--method slices2d|slices3d|shearwarp|raycast|reference|auto]\n"
    "                   [--gl auto|egl|osmesa] [--repeat N] [--data-root DIR]\n"
    "                   [--chain-integration volume|point]  (point: reference only, the chain\n"
    "                   evaluated at the voxels the rays touch)\n"
    "                   [--frames N [--orbit-deg 360] [--fps 25] [--over-time]]  (an orbit\n"
    "                   movie: --out frames_%04d.png, or .mp4/.webm through ffmpeg; progress on\n"
    "                   stderr; --over-time: the frames step through every time point of the\n"
    "                   volume, an equal share each, --orbit-deg 0 for the view alone)\n"
    "                   [--slice x|y|z:INDEX]  (the slice view instead: voxel plane INDEX\n"
    "                   across that axis of the chain output, the channels' colour maps mixed\n"
    "                   over black, as GET .../slice answers it)";

struct Options {
  std::string scene, out, gl = "auto";
  std::optional<std::string> data_root;  // given: names resolve inside it, as in the server
  std::optional<std::string> method;
  int repeat = 1;
  bool point_based = false;
  int frames = 0;  // 0: one image
  double orbit_deg = 360, fps = 25;
  bool over_time = false;  // the movie's frames step through the volume's time points
  std::optional<std::pair<int, std::int64_t>> slice;  // --slice: axis (0..2) and plane index
};

UserError usage_error(const std::string& flag, const std::string& message) {
  return UserError("usage", flag, message + "\n" + kUsage);
}

Options parse_args(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h")
      throw usage_error(flag, "renders one scene to an image file");
    if (flag == "--over-time") {
      o.over_time = true;
      continue;
    }
    if (i + 1 >= argc) throw usage_error(flag, flag + " needs a value");
    const std::string value = argv[++i];
    if (flag == "--scene") {
      o.scene = value;
    } else if (flag == "--out") {
      o.out = value;
    } else if (flag == "--method") {
      o.method = value;
    } else if (flag == "--gl") {
      o.gl = value;
    } else if (flag == "--data-root") {
      o.data_root = value;
    } else if (flag == "--chain-integration") {
      if (value != "volume" && value != "point")
        throw usage_error(flag, "--chain-integration must be volume or point");
      o.point_based = value == "point";
    } else if (flag == "--repeat") {
      const double r = cli::parse_number(flag, value, kUsage);
      if (r < 1 || r > 10000 || r != static_cast<int>(r))
        throw usage_error(flag, "--repeat must be an integer in [1, 10000]");
      o.repeat = static_cast<int>(r);
    } else if (flag == "--frames") {
      const double n = cli::parse_number(flag, value, kUsage);
      if (n < 1 || n > 100000 || n != static_cast<int>(n))
        throw usage_error(flag, "--frames must be an integer in [1, 100000]");
      o.frames = static_cast<int>(n);
    } else if (flag == "--orbit-deg") {
      o.orbit_deg = cli::parse_number(flag, value, kUsage);
      if (std::abs(o.orbit_deg) > 36000)
        throw usage_error(flag, "--orbit-deg must be in [-36000, 36000]");
    } else if (flag == "--slice") {
      const std::string axes = "xyz";
      const auto colon = value.find(':');
      if (value.size() < 3 || colon != 1 || axes.find(value[0]) == std::string::npos)
        throw usage_error(flag, "--slice must be x:INDEX, y:INDEX or z:INDEX");
      const double index = cli::parse_number(flag, value.substr(2), kUsage);
      if (index < 0 || index != std::floor(index) || index > 1e9)
        throw usage_error(flag, "--slice's INDEX must be a whole number of at least 0");
      o.slice = {{static_cast<int>(axes.find(value[0])), static_cast<std::int64_t>(index)}};
    } else if (flag == "--fps") {
      o.fps = cli::parse_number(flag, value, kUsage);
      if (!(o.fps > 0 && o.fps <= 240)) throw usage_error(flag, "--fps must be in (0, 240]");
    } else {
      throw usage_error(flag, "unknown option " + flag);
    }
  }
  if (o.scene.empty()) throw usage_error("--scene", "--scene is required");
  if (o.out.empty()) throw usage_error("--out", "--out is required");
  if (o.over_time && o.frames == 0) throw usage_error("--over-time", "--over-time needs --frames");
  if (o.over_time && o.point_based)
    throw usage_error("--over-time", "--over-time renders with --chain-integration volume");
  if (o.slice && (o.frames > 0 || o.point_based))
    throw usage_error("--slice", "--slice draws one slice view: no --frames or --chain-integration");
  return o;
}

// The scene's volume at its time point: the embedded demo, a file confined to --data-root exactly
// as the server confines it (no escapes by "..", symlinks or a detached header's data file), or
// without --data-root any path the user names.
std::shared_ptr<const Volume> load_scene_volume(const protocol::VolumeSpec& v,
                                                const std::optional<std::string>& data_root) {
  if (data_root || v.path == "demo")
    return store::VolumeStore(data_root.value_or(""), LoadOptions{}.memory_budget,
                              store::default_source())
        .acquire(v.path, v.time, v.spacing);
  if (v.path.find('\0') != std::string::npos)
    throw field_error("volume.path", "must not contain a NUL character");
  LoadOptions o;
  o.time = v.time;
  Volume loaded = load_volume(v.path, o);
  return std::make_shared<const Volume>(v.spacing ? store::respaced(loaded, *v.spacing)
                                                  : std::move(loaded));
}

// The time points the scene's volume holds (probed; the demo has one).
int time_points(const protocol::VolumeSpec& v, const std::optional<std::string>& data_root) {
  if (v.path == "demo") return 1;
  return probe_volume(data_root ? store::VolumeStore(*data_root, 0, store::default_source())
                                      .resolve(v.path)
                                      .string()
                                : v.path)
      .times;
}

// The volume channels the scene shows (protocol::shown_channels), from one load.
std::vector<std::shared_ptr<const Field>> load_channels(const protocol::Scene& scene,
                                                        const Volume& v) {
  std::vector<std::shared_ptr<const Field>> out;
  for (const protocol::ChannelSpec& c : protocol::shown_channels(scene)) {
    if (c.channel >= v.channel_count())
      throw field_error(scene.channels.empty() ? "volume.channel" : "channels",
                        "channel " + std::to_string(c.channel) +
                            " must be below the volume's channel count (" +
                            std::to_string(v.channel_count()) + ")");
    out.push_back(v.channels[static_cast<std::size_t>(c.channel)]);
  }
  return out;
}

// --gl: "auto", "egl" (a GPU through the EGL device platform, else EGL surfaceless), "osmesa",
// or one of the gl module's own names.
gl::Context make_context(const std::string& name) {
  if (name != "egl") return gl::Context::create(gl::parse_backend(name));
  try {
    return gl::Context::create(gl::Backend::egl_device);
  } catch (const UserError&) {
    return gl::Context::create(gl::Backend::egl_surfaceless);
  }
}

// A renderer and the GL context it needs (declared first, so destroyed after the renderer), and
// for "auto" the setting it stands for.
struct Method {
  std::unique_ptr<gl::Context> context;
  std::unique_ptr<Renderer> renderer;
  std::optional<autoselect::Setting> setting;
};

Method make_method(const std::string& method, const std::string& gl_name) {
  Method m;
  if (method == "auto") {
    // The calibration includes the GL methods when a context can be made; without one the CPU
    // methods still compete.
    try {
      m.context = std::make_unique<gl::Context>(make_context(gl_name));
    } catch (const UserError&) {
      m.context.reset();
    }
    m.setting = autoselect::choose_setting(false, m.context.get());
    m.renderer = autoselect::make_renderer(m.setting->method, m.context.get());
    return m;
  }
  if (methods::needs_gl(method)) m.context = std::make_unique<gl::Context>(make_context(gl_name));
  m.renderer = autoselect::make_renderer(method, m.context.get());
  if (!m.renderer)
    throw field_error("render.method", "method " + method + " is not available in ivie-render");
  return m;
}

// Each channel the scene shows of `v` through its own chain into `input` and the point maps of
// `params`, as the server does (pipeline::FrameService).
void classify(const protocol::Scene& scene, const Volume& v, filters::ChainEvaluator& evaluator,
              RenderInput& input, RenderParams& params) {
  const auto fields = load_channels(scene, v);
  const auto shown = protocol::shown_channels(scene);
  input.channels.clear();
  for (std::size_t c = 0; c < shown.size(); ++c) {
    const filters::ChainOutput chain = evaluator.evaluate(shown[c].chain, fields[c]);
    if (c == 0) {
      input.field = chain.field;
      if (scene.render.mode == Mode::boundary)
        input.gradient = filters::gradient_magnitude(*chain.field);
      params.point_map = chain.point_map;
    }
    if (params.channels.empty()) continue;
    input.channels.push_back(chain.field);
    params.channels[c].point_map = chain.point_map;
  }
}

// --slice: the slice view of the classified channels (renderer/orthoview, as the server's
// GET .../slice draws it) written to --out, and its JSON line.
int write_slice(const Options& o, const protocol::Scene& scene, const RenderInput& input,
                const RenderParams& params) {
  const auto [axis, index] = *o.slice;
  const std::int64_t n = input.field->dims[static_cast<std::size_t>(axis)];
  if (index >= n)
    throw usage_error("--slice", "--slice's INDEX must be below " + std::to_string(n) +
                                     " (the volume's voxels along " + "xyz"[axis] + ")");
  std::vector<ChannelView> views;
  if (params.channels.empty())
    views.push_back({input.field.get(), &params.colormap, &params.point_map});
  for (std::size_t c = 0; c < params.channels.size(); ++c)
    views.push_back({input.channels[c].get(), &params.channels[c].colormap,
                     &params.channels[c].point_map});
  int width = 0, height = 0;
  orthoview::image_size(orthoview::plane_axes(*views.front().field, axis), width, height);
  const Image image = orthoview::render_slice(views, axis, index, width, height);
  imageio::write_image(o.out, image, scene.image.quality,
                       imageio::parse_subsampling(scene.image.subsampling));
  std::cout << json{{"slice", {{"axis", std::string(1, "xyz"[axis])}, {"index", index}}},
                    {"width", width},
                    {"height", height},
                    {"out", o.out}}
                   .dump()
            << std::endl;
  return 0;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int run(const Options& o) {
  const json doc = cli::read_json_file(o.scene);
  protocol::Scene scene = protocol::parse_scene(doc);
  if (o.method) scene = protocol::merge_scene(scene, json{{"render", {{"method", *o.method}}}});

  filters::ChainEvaluator evaluator(std::size_t{1} << 30);
  const auto loaded = load_scene_volume(scene.volume, o.data_root);
  // A multi-channel volume the scene leaves to IVIE opens as the server opens it: a composite.
  if (display::wants_default_channels(doc, *loaded))
    scene = protocol::merge_scene(scene, json{{"channels", display::default_channels(*loaded)}});
  const auto fields = load_channels(scene, *loaded);
  const auto& volume = fields.front();
  RenderInput input;
  RenderParams params = protocol::render_params(scene, volume->box());
  std::unique_ptr<filters::PointEvaluator> points;
  if (o.point_based) {
    if (scene.render.method != "reference" || scene.render.mode == Mode::boundary)
      throw usage_error(
          "--chain-integration",
          "--chain-integration point needs the reference method and a mode other than boundary");
    points = std::make_unique<filters::PointEvaluator>(evaluator, scene.chain, volume);
    input.field = volume;
    input.voxels = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
      return points->value(i, j, k);
    };
    params.point_map = points->point_map();
  } else {
    classify(scene, *loaded, evaluator, input, params);
  }
  if (o.point_based && !params.channels.empty())
    throw usage_error("--chain-integration", "--chain-integration point renders one channel");
  if (o.slice) return write_slice(o, scene, input, params);

  Method method = make_method(scene.render.method, o.gl);
  // auto picks a method that renders what the scene asks for; others say what they cannot.
  if (method.setting && !methods::supported(method.setting->method, params)) {
    method.setting = autoselect::Setting{methods::fallback_method(params), 1.0};
    method.renderer = autoselect::make_renderer(method.setting->method, nullptr);
  }
  methods::require_supported(method.setting ? method.setting->method : scene.render.method, params);
  Renderer* renderer = method.renderer.get();
  // Every frame as the server draws a still: to the scene's error target (renderer/target),
  // checked by reference rays, the class's rung learned over a movie's frames; the reference
  // and point-based evaluation draw as they are.
  const std::string drawn = method.setting ? method.setting->method : scene.render.method;
  std::map<std::string, std::unique_ptr<Renderer>> others;
  const target::Methods by_name{
      [&](const std::string& m) -> Renderer& {
        if (m == drawn) return *renderer;
        auto& r = others[m];
        if (!r) r = autoselect::make_renderer(m, method.context.get());
        if (!r) throw field_error("render.method", "method " + m + " is not available here");
        return *r;
      },
      [](const std::string& m) { return m; }};
  const ReferenceRenderer reference;
  target::Search search;
  std::optional<target::Drawn> last;
  auto draw = [&] {
    if (drawn == "reference" || points) return renderer->render(input, params);
    last = target::draw(by_name, drawn, reference, input, params, scene.render.target_db, search);
    RenderResult r = last->result;
    r.render_ms = last->total_ms;  // every rung drawn and checked
    return r;
  };
  // Scale bar, axes and box over each frame, as the server draws them.
  const overlay::Options marks{scene.image.scale_bar, scene.image.axes, scene.image.box};
  RenderResult result;
  std::vector<double> times;
  if (o.frames == 0) {
    for (int i = 0; i < o.repeat; ++i) {
      result = draw();
      times.push_back(result.render_ms);
    }
    overlay::draw(result.image, params.camera, volume->box(), loaded->unit, marks);
    imageio::write_image(o.out, result.image, scene.image.quality,
                         imageio::parse_subsampling(scene.image.subsampling));
  } else {
    const int time_count = o.over_time ? time_points(scene.volume, o.data_root) : 1;
    if (o.over_time && time_count > o.frames)
      throw usage_error("--frames", "--over-time through " + std::to_string(time_count) +
                                        " time points needs at least as many frames");
    movie::Writer writer(movie::parse_target(o.out), params.width, params.height, o.fps,
                         scene.image.quality);
    int time = scene.volume.time;
    for (int k = 0; k < o.frames; ++k) {
      // Each time point an equal share of the frames, in order.
      if (const int t = static_cast<int>(std::int64_t{k} * time_count / o.frames);
          o.over_time && t != time) {
        protocol::VolumeSpec at = scene.volume;
        at.time = time = t;
        classify(scene, *load_scene_volume(at, o.data_root), evaluator, input, params);
      }
      params.camera = movie::frame_camera(scene.camera, volume->box(), k, o.frames, o.orbit_deg);
      result = draw();
      times.push_back(result.render_ms);
      overlay::draw(result.image, params.camera, volume->box(), loaded->unit, marks);
      writer.write(result.image);
      std::fprintf(stderr, "ivie-render: frame %d/%d (%.1f ms)\n", k + 1, o.frames,
                   result.render_ms);
    }
    writer.close();
  }

  const std::string device = renderer->device();
  json line = {{"method", last ? last->method : renderer->method()},
               {"gl_renderer", method.context ? json(method.context->renderer()) : json(nullptr)},
               {"device", device},
               {"slices", result.slices},
               {"render_ms", median(times)},
               {"width", result.image.width},
               {"height", result.image.height},
               {"out", o.out}};
  if (points) line["voxels_computed"] = points->voxels_computed();
  if (last && last->checked) line["estimated_db"] = last->estimate.db;
  if (o.frames > 0) line["frames"] = o.frames;
  std::cout << line.dump() << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return ivie::cli::run("ivie-render", [&] { return run(parse_args(argc, argv)); });
}
