// Frame planning, rendering, encoding and caching. Depends on: server modules, protocol,
// renderer/{imageio,reference,methods}.
#include "server/pipeline/pipeline.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <chrono>
#include <cmath>
#include <deque>
#include <mutex>

#include "renderer/core/clock.h"
#include "renderer/core/errors.h"
#include "renderer/filters/ops.h"
#include "renderer/imageio/imageio.h"
#include "renderer/methods/methods.h"
#include "renderer/overlay/overlay.h"
#include "renderer/reference/reference.h"

namespace ivie::pipeline {

namespace {
using Clock = std::chrono::steady_clock;

// The axis the view looks down most: the one slices2d draws its stack along.
int view_axis(const Camera& c) {
  const glm::dvec3 forward = glm::abs(c.center - c.eye);
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (forward[a] > forward[axis]) axis = a;
  return axis;
}

// Ray casters take a step instead of a slice count: the same number of samples along the axis.
void apply_slices(const std::string& method, RenderParams& p, int slices, int full) {
  if (method == "reference") {
    if (slices > 0) p.step = kReferenceDefaultStep * full / slices;
  } else {
    p.slices = slices;
  }
}

std::vector<std::uint8_t> encode(const Image& image, const protocol::ImageSpec& spec) {
  if (spec.format == protocol::ImageFormat::png) return imageio::encode_png(image);
  return imageio::encode_jpeg(image, spec.quality, imageio::parse_subsampling(spec.subsampling));
}

const char* format_name(protocol::ImageFormat f) {
  return f == protocol::ImageFormat::png ? "png" : "jpeg";
}

// What decides which method draws a still fastest, for SceneChooser: the volume and its shown
// channels, the mode and what reaches every sample (shading, clipping, classification), the image
// and how magnified it is (the pixel footprint in half octaves); not the view's direction, the
// colour map's points or the chain's parameters, which each still may change.
std::string scene_class(const session::Snapshot& s, const RenderParams& p) {
  const Field& f = *s.volume->channels.at(0);
  const double footprint = pixel_footprint(p.camera, f.box(), p.height) / f.unit();
  return s.volume->name + "|t" + std::to_string(s.scene.volume.time) + "|c" +
         std::to_string(s.scene.volume.channel) + "x" + std::to_string(std::max<std::size_t>(p.channels.size(), 1)) +
         "|" + to_string(p.mode) + (p.shading.enabled ? "|lit" : "") + (p.clip.active() ? "|clip" : "") + "|k" +
         std::to_string(static_cast<int>(p.classification)) + "|" + std::to_string(p.width) + "x" +
         std::to_string(p.height) + "|z" + std::to_string(std::lround(2 * std::log2(footprint)));
}
}  // namespace

std::vector<std::int64_t> slice_indices(std::int64_t n, int slices) {
  assert(n >= 1 && slices >= 1 && "pipeline::slice_indices(): empty");
  std::vector<std::int64_t> out(static_cast<std::size_t>(slices), 0);
  for (int k = 1; k < slices; ++k)
    out[static_cast<std::size_t>(k)] = std::llround(
        static_cast<double>(k) * static_cast<double>(n - 1) / static_cast<double>(slices - 1));
  return out;
}

namespace {
// The key of a chain (or of its first `count` stages) on an input field.
std::string chain_key(const Field& input, const filters::Chain& chain, std::size_t count) {
  const filters::Chain prefix(
      chain.begin(), chain.begin() + static_cast<std::ptrdiff_t>(std::min(count, chain.size())));
  return std::to_string(input.id) + "|" + filters::to_json(prefix).dump();
}

// Copies layer `from` along `axis` of `src` into layer `to` of `dst` (float32 fields whose other
// two extents agree).
void copy_layer(const Field& src, std::int64_t from, Field& dst, std::int64_t to, int axis) {
  const auto a = static_cast<std::size_t>(axis);
  const auto in = src.samples<float>();
  auto out = dst.samples_mut<float>();
  Dims at{0, 0, 0};
  Dims end = src.dims;
  end[a] = 1;
  for (at[2] = 0; at[2] < end[2]; ++at[2])
    for (at[1] = 0; at[1] < end[1]; ++at[1])
      for (at[0] = 0; at[0] < end[0]; ++at[0]) {
        Dims s = at, d = at;
        s[a] = from, d[a] = to;
        out[static_cast<std::size_t>((d[2] * dst.dims[1] + d[1]) * dst.dims[0] + d[0])] =
            in[static_cast<std::size_t>((s[2] * src.dims[1] + s[1]) * src.dims[0] + s[0])];
      }
}
}  // namespace

// Whole chain outputs computed in the background for motion frames at one time, at most.
constexpr std::size_t kBackground = 2;

ChainRunner evaluator_runner(std::shared_ptr<filters::ChainEvaluator> evaluator) {
  struct State {
    std::mutex mutex;
    std::deque<std::pair<std::uint64_t, std::shared_ptr<const Field>>> gradients;  // newest first
    std::map<std::string, double>
        stage_ms;  // chain_key of a prefix -> the time its last stage took
    std::map<std::string, std::shared_future<filters::ChainOutput>>
        background;                           // whole outputs running
    std::map<std::string, bool> done;         // chain_key -> the whole output has been computed
    std::map<std::string, Filtered> partial;  // chain_key|axis|slices -> a motion frame's slices
  };
  auto state = std::make_shared<State>();

  // Records the compute times of the stages computed now; the times of every stage shown.
  auto times = [state](const Field& input, const filters::Chain& chain,
                       const std::vector<filters::StageTiming>& t) {
    std::vector<std::optional<double>> out(chain.size());
    const std::lock_guard lock(state->mutex);
    for (const auto& s : t) {
      const std::string key = chain_key(input, chain, s.index + 1);
      if (!s.cached && !s.folded) state->stage_ms[key] = s.ms;
      const auto it = state->stage_ms.find(key);
      if (s.index < out.size()) out[s.index] = it == state->stage_ms.end() ? s.ms : it->second;
    }
    return out;
  };

  ChainRunner runner;
  runner.full = [evaluator, state, times](const Volume& volume, int channel,
                                          const filters::Chain& chain, bool need_gradient) {
    const auto& input = volume.channels.at(static_cast<std::size_t>(channel));
    const std::string key = chain_key(*input, chain, chain.size());
    std::shared_future<filters::ChainOutput> background;
    {
      const std::lock_guard lock(state->mutex);
      if (auto it = state->background.find(key); it != state->background.end())
        background = it->second;
    }
    filters::ChainOutput out = evaluator->evaluate(chain, input);
    // Stages the background evaluation computed are cached now: record its times first.
    if (background.valid() &&
        background.wait_for(std::chrono::seconds(0)) == std::future_status::ready)
      times(*input, chain, background.get().timings);
    Filtered f{out.field, out.point_map, nullptr, 0.0, times(*input, chain, out.timings), false};
    for (const auto& t : out.timings) f.ms += t.ms;
    const std::lock_guard lock(state->mutex);
    if (state->done.size() > 1024)
      state->done.clear();  // a bound: forgetting only costs a partial frame
    if (state->stage_ms.size() > 4096)
      state->stage_ms.clear();  // a bound: forgetting only loses the times of old chains
    state->done[key] = true;
    state->background.erase(key);
    std::erase_if(state->partial, [&](const auto& p) { return p.first.starts_with(key + "|"); });
    if (!need_gradient) return f;
    for (const auto& [id, g] : state->gradients)
      if (id == out.field->id) f.gradient = g;
    if (!f.gradient) {
      const auto t0 = Clock::now();
      f.gradient = filters::gradient_magnitude(*out.field);
      f.ms += ms_since(t0);
      state->gradients.emplace_front(out.field->id, f.gradient);
      if (state->gradients.size() > 4) state->gradients.pop_back();
    }
    return f;
  };
  // Finished background outputs live on in the evaluator's cache (within its budget): their
  // futures would otherwise keep every chain edit's whole output alive.
  const auto drop_finished = [](auto& background) {
    std::erase_if(background, [](const auto& b) {
      return b.second.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
    });
  };
  runner.partial = [evaluator, state, drop_finished](const Volume& volume, int channel,
                                                     const filters::Chain& chain, int axis,
                                                     int slices) -> std::optional<Filtered> {
    if (filters::voxel_stages(chain).empty() || slices < 2) return std::nullopt;
    const auto& input = volume.channels.at(static_cast<std::size_t>(channel));
    const std::string key = chain_key(*input, chain, chain.size());
    const std::string pkey = key + "|" + std::to_string(axis) + "|" + std::to_string(slices);
    {
      const std::lock_guard lock(state->mutex);
      if (state->done.count(key)) return std::nullopt;
      drop_finished(state->background);
      auto bg = state->background.find(key);
      if (bg == state->background.end()) {
        // The whole output for the next still frame; evaluate() joins it instead of starting
        // over. At most kBackground run at once: an edit burst does not start one per edit.
        if (state->background.size() < kBackground)
          state->background.emplace(key, evaluator->evaluate_async(chain, input));
      } else if (bg->second.wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
        return std::nullopt;  // the whole output is cached: full() takes it
      }
      if (auto it = state->partial.find(pkey); it != state->partial.end()) {
        Filtered again = it->second;
        again.ms = 0;
        return again;
      }
    }
    const auto a = static_cast<std::size_t>(axis);
    // Each computed layer costs the chain on it and its halo: 1 + 2h layers of the first stage,
    // h the stages' summed reach along the axis. Few enough layers that this is at most half
    // the whole volume's cost, or none (the frame then waits for the whole output).
    std::int64_t halo = 0;
    for (const std::size_t i : filters::voxel_stages(chain))
      halo += filters::Operator(chain[i], i, input->dims, input->spacing).halo()[a];
    slices =
        static_cast<int>(std::min<std::int64_t>(slices, input->dims[a] / (2 * (1 + 2 * halo))));
    if (slices < 4) return std::nullopt;
    const std::vector<std::int64_t> at = slice_indices(input->dims[a], slices);
    Dims dims = input->dims;
    dims[a] = slices;
    Spacing spacing = input->spacing;
    // The same box: `slices` layers spread over the volume's extent along the axis.
    spacing[a] = input->spacing[a] * static_cast<double>(input->dims[a] - 1) / (slices - 1);
    Field field = make_field(dims, spacing, SampleType::float32);
    Filtered f;
    f.partial = true;
    // Layers whose halos touch are one slab: the halos are computed once.
    for (std::size_t k = 0; k < at.size();) {
      std::size_t e = k + 1;
      while (e < at.size() && at[e] <= at[e - 1] + 2 * halo + 1) ++e;
      const filters::SliceOutput out =
          evaluator->evaluate_slices(chain, input, axis, at[k], at[e - 1] + 1);
      assert(out.slab->type == SampleType::float32 &&
             "pipeline::partial(): a voxel stage's slab is float32");
      for (std::size_t i = k; i < e; ++i)
        copy_layer(*out.slab, at[i] - out.lo, field, static_cast<std::int64_t>(i), axis);
      if (k == 0) f.point_map = out.point_map;
      for (const auto& t : out.timings) f.ms += t.ms;
      k = e;
    }
    finish_field(field);
    f.field = std::make_shared<const Field>(std::move(field));
    const std::lock_guard lock(state->mutex);
    // Only the newest chain's motion slices are worth keeping: an older chain's are stale.
    std::erase_if(state->partial, [&](const auto& p) { return !p.first.starts_with(key + "|"); });
    state->partial[pkey] = f;
    return f;
  };
  runner.bytes = [evaluator, state] {
    std::size_t n = evaluator->stats().bytes;
    const std::lock_guard lock(state->mutex);
    for (const auto& g : state->gradients) n += g.second->bytes.capacity();
    for (const auto& p : state->partial) n += p.second.field->bytes.capacity();
    return n;
  };
  // A finished background output not in the evaluator's cache any more lives on in its future:
  // memory that `bytes` cannot see. Running ones finish into the cache.
  runner.release = [state, drop_finished] {
    const std::lock_guard lock(state->mutex);
    drop_finished(state->background);
    state->gradients.clear();
    state->partial.clear();
  };
  return runner;
}

const Field& scene_channel(const session::Snapshot& s) {
  const int c = s.scene.volume.channel;
  if (c < 0 || c >= s.volume->channel_count())
    throw field_error("volume.channel",
                      "the volume has " + std::to_string(s.volume->channel_count()) +
                          " channel(s); channel " + std::to_string(c) + " does not exist");
  return s.volume->channel(c);
}

double frame_samples(const session::Snapshot& s, const FrameOptions& o) {
  const Field& f = scene_channel(s);
  const protocol::RenderSpec& r = s.scene.render;
  const double diagonal = 2 * f.box().radius() / f.unit();
  const double per_ray = r.slices > 0 ? r.slices : r.step > 0 ? diagonal / r.step : diagonal;
  return o.image.width * static_cast<double>(o.image.height) * std::max(1.0, per_ray);
}

bool heavy_frame(const session::Snapshot& s, const FrameOptions& o) {
  if (s.scene.render.method == "reference") return true;
  return !o.motion && frame_samples(s, o) > kHeavySamples;
}

void check_cost(const session::Snapshot& s, const FrameOptions& o) {
  if (o.max_samples <= 0) return;
  const double samples = frame_samples(s, o);
  if (samples <= o.max_samples) return;
  // The field named is the one the scene set that asks for the samples along each ray, else
  // the image's size.
  const protocol::RenderSpec& r = s.scene.render;
  const char* field = r.slices > 0 ? "render.slices" : r.step > 0 ? "render.step" : "image.width";
  char what[320];
  std::snprintf(what, sizeof what,
                "%s: a %dx%d frame of this scene takes about %.3g samples, over the server's "
                "limit of %.3g (--max-frame-samples): lower image.width/height or render.slices, "
                "or raise render.step",
                field, o.image.width, o.image.height, samples, o.max_samples);
  throw UserError("too_costly", field, what);
}

void check_scene(const session::Snapshot& s) {
  scene_channel(s);
  const Volume& v = *s.volume;
  for (const protocol::ChannelSpec& c : protocol::shown_channels(s.scene)) {
    if (c.channel < 0 || c.channel >= v.channel_count())
      throw field_error("channels", "the volume has " + std::to_string(v.channel_count()) +
                                        " channel(s); channel " + std::to_string(c.channel) +
                                        " does not exist");
    for (std::size_t i = 0; i < c.chain.size(); ++i)
      if (c.chain[i].enabled) filters::Operator(c.chain[i], i, v.dims(), v.spacing());
  }
}

FrameService::FrameService(ChainRunner chain, std::size_t cache_bytes,
                           prometheus::Registry& metrics, std::function<bool()> auto_calibrated,
                           RegionSource regions)
    : chain_(std::move(chain)),
      auto_calibrated_(std::move(auto_calibrated)),
      cache_(cache_bytes),
      regions_(std::move(regions)),
      metrics_(metrics) {
  metrics_.counter("ivie_frames_total", "Frames rendered, by method and mode (motion or still)");
  metrics_.histogram("ivie_frame_render_seconds", "Render time of a frame, readback included",
                     {0.005, 0.01, 0.02, 0.033, 0.05, 0.1, 0.2, 0.5, 1, 2, 5});
  metrics_.histogram("ivie_frame_encode_seconds", "Encode time of a frame",
                     {0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2});
  metrics_.histogram("ivie_frame_chain_seconds", "Chain evaluation time of a frame (0 when cached)",
                     {0.001, 0.01, 0.1, 1, 10});
}

FrameService::Plan FrameService::plan(const session::Snapshot& s, const FrameOptions& o,
                                      const std::string& method, bool auto_calibrated) const {
  const Field& f = scene_channel(s);
  Plan p;
  // The box ivie-render gives render_params(): a session's frame is ivie-render's image. A
  // volume's part is drawn where it lies: the camera and clipping are set in the whole volume's
  // world and moved into the part's, whose voxel (0,0,0) is at the origin.
  const auto& part = s.volume->part;
  p.params = protocol::render_params(s.scene, part ? part->whole : f.box());
  if (part) shift_world(p.params, -part->origin);
  p.params.width = o.image.width;
  p.params.height = o.image.height;
  p.model_key = method + "|" + s.volume->name + "|" + std::to_string(s.scene.volume.channel);
  p.axis = view_axis(p.params.camera);
  // What the renderer drew for slices = 0 along this axis; one slice per voxel until then.
  p.full = models_.full_slices(p.model_key, p.axis,
                               static_cast<int>(f.dims[static_cast<std::size_t>(p.axis)]));
  if (o.motion) {
    p.quality = models_.choose(p.model_key, format_name(o.image.format),
                               s.settings.motion_budget_ms * o.budget_share, p.full,
                               o.image.width, o.image.height, o.upscale);
    if (s.scene.render.slices > 0)
      p.quality.slices = std::min(p.quality.slices, s.scene.render.slices);
  } else {
    // A still's work is the error target's choice (render.target_db, renderer/target), not the
    // calibration's slice factor.
    p.quality = {s.scene.render.slices, 1.0};
  }
  apply_slices(method, p.params, p.quality.slices, p.full);
  protocol::Scene shown = s.scene;
  shown.image = o.image;
  p.key = protocol::to_json(shown).dump() + "|" + field_tag(s, o) + "|" +
          (o.motion ? "motion " + std::to_string(p.quality.slices) + " " +
                          std::to_string(p.quality.scale) + (o.upscale ? "" : " render size")
                    : "still") +
          (s.scene.render.method == "auto" ? auto_calibrated ? "|auto" : "|auto provisional" : "");
  return p;
}

std::optional<LevelRegion> FrameService::still_region(const session::Snapshot& s,
                                                      const FrameOptions& o) const {
  const Volume& v = *s.volume;
  if (o.motion || !regions_ || v.part || v.level == 0 || v.level_count() == 1 ||
      s.scene.volume.spacing)
    return std::nullopt;
  // Halos in level 0's voxels, the most any level's region needs.
  const LevelInfo& finest = v.levels.front();
  int halo = 2;  // trilinear samples and central-difference gradients
  for (const protocol::ChannelSpec& c : protocol::shown_channels(s.scene))
    for (std::size_t i = 0; i < c.chain.size(); ++i) {
      if (!c.chain[i].enabled) continue;
      try {
        const filters::Operator op(c.chain[i], i, finest.dims, finest.spacing);
        if (op.needs_whole_input()) return std::nullopt;
        halo += static_cast<int>(std::max({op.halo()[0], op.halo()[1], op.halo()[2]}));
      } catch (const UserError&) {
        return std::nullopt;  // a stage level 0 cannot take (a sigma of too many voxels)
      }
    }
  // The camera as plan() sets it for the whole box.
  Box box = scene_channel(s).box();
  const Camera camera = s.scene.camera.resolve(box);
  if (const auto& clip = s.scene.clip.box) {
    box.lo = glm::max(box.lo, clip->lo), box.hi = glm::min(box.hi, clip->hi);
    if (glm::any(glm::greaterThan(box.lo, box.hi))) return std::nullopt;
  }
  const auto seen = visible_box(camera, o.image.width, o.image.height, box, s.scene.clip.planes);
  if (!seen) return std::nullopt;
  const Dims d = v.dims();
  return region_for_view(v.levels, v.level, *seen, pixel_footprint(camera, *seen, o.image.height),
                         halo, d[0] * d[1] * d[2]);
}

namespace {
// The frame key's words for region `r` of the pyramid whose resident level's field is `f`.
std::string region_tag(const Field& f, const LevelRegion& r) {
  return "field " + std::to_string(f.id) + " region L" + to_string(r);
}
}  // namespace

std::string FrameService::field_tag(const session::Snapshot& s, const FrameOptions& o) const {
  if (s.volume->part) return s.volume->part->key;
  const auto r = still_region(s, o);
  return r ? region_tag(scene_channel(s), *r) : "field " + std::to_string(scene_channel(s).id);
}

std::string FrameService::key(const session::Snapshot& s, const FrameOptions& o) const {
  return plan(s, o, s.scene.render.method, auto_calibrated_ && auto_calibrated_()).key;
}

pool::FramePtr FrameService::cached(const std::string& key) { return cache_.find(key); }

Filtered FrameService::filtered(const session::Snapshot& s, int channel) const {
  scene_channel(s);
  const auto& entries = s.scene.channels;
  const int n = entries.empty() ? 1 : static_cast<int>(entries.size());
  if (channel < 0 || channel >= n)
    throw field_error("channel", "the scene has " + std::to_string(n) + " channel entr" +
                                     (n == 1 ? "y" : "ies") + "; entry " + std::to_string(channel) +
                                     " does not exist");
  if (entries.empty())
    return chain_.full(*s.volume, s.scene.volume.channel, s.scene.chain,
                       s.scene.render.mode == Mode::boundary);
  const protocol::ChannelSpec& c = entries[static_cast<std::size_t>(channel)];
  if (c.channel >= s.volume->channel_count())
    throw field_error("channels[" + std::to_string(channel) + "].channel",
                      "the volume has " + std::to_string(s.volume->channel_count()) +
                          " channel(s); channel " + std::to_string(c.channel) + " does not exist");
  return chain_.full(*s.volume, c.channel, c.chain, false);
}

std::vector<Filtered> FrameService::shown(const session::Snapshot& s) const {
  scene_channel(s);
  std::vector<Filtered> out;
  for (const protocol::ChannelSpec& c : protocol::shown_channels(s.scene)) {
    if (c.channel >= s.volume->channel_count())
      throw field_error("channels", "the volume has " + std::to_string(s.volume->channel_count()) +
                                        " channel(s); channel " + std::to_string(c.channel) +
                                        " does not exist");
    out.push_back(chain_.full(*s.volume, c.channel, c.chain,
                              out.empty() && s.scene.render.mode == Mode::boundary));
  }
  return out;
}

pool::FramePtr FrameService::render(pool::Workspace& ws, const session::Snapshot& s,
                                    const FrameOptions& o) {
  if (const auto need = still_region(s, o)) {
    // The still draws the finer region; where it cannot be had (over the memory budget), the
    // resident level draws it and is cached as this scene's still.
    std::shared_ptr<const Volume> region;
    try {
      region = regions_(s, *need);
    } catch (const UserError&) {
    }
    if (region) {
      auto part = std::make_shared<Volume>(*region);
      const Spacing& sp = s.volume->levels[static_cast<std::size_t>(need->level)].spacing;
      const glm::dvec3 lo(static_cast<double>(need->lo[0]), static_cast<double>(need->lo[1]),
                          static_cast<double>(need->lo[2]));
      part->part = Volume::Part{lo * glm::dvec3(sp[0], sp[1], sp[2]), scene_channel(s).box(),
                                region_tag(scene_channel(s), *need)};
      session::Snapshot drawn = s;
      drawn.volume = std::move(part);
      return render(ws, drawn, o);
    }
  }
  std::string method = s.scene.render.method;
  bool calibrated = false;
  if (method == "auto") {
    const pool::AutoChoice a = ws.resolve_auto(o.motion);
    method = a.method, calibrated = a.calibrated;
  }
  Plan p = plan(s, o, method, calibrated);
  const bool auto_still = s.scene.render.method == "auto" && !o.motion;
  std::string still_class;
  autoselect::SceneChooser::Choice choice;
  if (auto_still) {
    // A still: the fastest method measured for this scene class (autoselect::SceneChooser),
    // trying the others while the scene is cheap enough, each only where it can run and render
    // what the scene asks for.
    still_class = scene_class(s, p.params);
    const auto usable = [&](const std::string& m) {
      if (!methods::supported(m, p.params)) return false;
      try {
        ws.renderer(m);
        return true;
      } catch (const UserError&) {
        return false;
      }
    };
    // A trial is stopped at twice the fastest (below: every method polls RenderParams::cancelled,
    // the GL ones between pieces of their draws), so each is tried while the class's stills take
    // up to an eighth of the frame limit.
    const double limit = o.max_render.count() > 0 ? static_cast<double>(o.max_render.count()) : 8000.0;
    const auto explore_ms = [&](const std::string&) { return limit / 8; };
    const std::string preferred = usable(method) ? method : methods::fallback_method(p.params);
    choice = still_chooser_.choose(still_class, preferred, usable, explore_ms);
    if (choice.method != method) {
      method = choice.method;
      p = plan(s, o, method, calibrated);
    }
  } else if (s.scene.render.method == "auto" && !methods::supported(method, p.params)) {
    // auto picks a method that renders what the scene asks for.
    method = methods::fallback_method(p.params);
    p = plan(s, o, method, calibrated);
  }
  methods::require_supported(method, p.params);
  if (auto hit = cache_.find(p.key)) return hit;
  // A frame nobody waits for any more (its client left while it queued) is not started.
  if (o.abandoned && o.abandoned())
    throw UserError("cancelled", "connection", "the client left before the frame");
  if (method == "reference" && o.max_render.count() > 0) {
    // Admitted by a cost estimate, not only by range checks: the CPU reference costs about its
    // sample count (half the box diagonal per ray on average), at >= 2e4 samples/ms on this
    // class of machine (measured ~1.3e4/ms per core); one that would run far past the frame
    // limit is refused before it takes the render thread.
    const Field& f = scene_channel(s);
    const double step = (p.params.step > 0 ? p.params.step : kReferenceDefaultStep) * f.unit();
    const double samples = p.params.width * static_cast<double>(p.params.height) *
                           f.box().radius() / std::max(step, 1e-30);
    const double estimate_ms = samples / 2e4;
    if (estimate_ms > 4.0 * static_cast<double>(o.max_render.count()))
      throw UserError("too_costly", "render.step",
                      "render.step: the reference would take about " +
                          std::to_string(std::lround(estimate_ms / 1000)) +
                          " s for this image, over the server's limit (--max-frame-ms " +
                          std::to_string(o.max_render.count()) +
                          "): raise render.step or lower image.width/height");
  }
  Renderer& renderer = ws.renderer(method);  // first: a method this thread cannot run fails fast

  // A motion frame right after a chain edit: only the slices it draws (slice-based methods).
  std::optional<Filtered> partial;
  if (o.motion && chain_.partial && method != "reference" &&
      s.scene.render.mode != Mode::boundary && s.scene.channels.empty()) {
    // The frame is a stand-in shown while the whole output computes: at most the model's
    // slice floor (the runner may draw fewer, see ChainRunner::partial).
    const int n =
        std::min(p.quality.slices > 0 ? p.quality.slices : p.full, adaptive::min_slices(p.full));
    partial = chain_.partial(*s.volume, s.scene.volume.channel, s.scene.chain, p.axis, n);
  }
  std::vector<Filtered> channels;
  if (partial)
    channels.push_back(std::move(*partial));
  else
    channels = shown(s);
  const Filtered& in = channels.front();
  p.params.point_map = in.point_map;
  RenderInput input{in.field, in.gradient};
  double chain_ms = 0;
  for (std::size_t c = 0; c < channels.size(); ++c) {
    chain_ms += channels[c].ms;
    // `channels` given: every channel shown, each with its chain's point map.
    if (p.params.channels.empty()) continue;
    input.channels.push_back(channels[c].field);
    p.params.channels[c].point_map = channels[c].point_map;
  }
  // One slice on each layer of the partial field (the slices computed): its layers span the box
  // as the renderer spreads its slices over it.
  if (in.partial)
    p.params.slices = static_cast<int>(in.field->dims[static_cast<std::size_t>(p.axis)]);
  const int w = o.image.width, h = o.image.height;
  p.params.width = std::max(1, static_cast<int>(std::lround(w * p.quality.scale)));
  p.params.height = std::max(1, static_cast<int>(std::lround(h * p.quality.scale)));
  const auto deadline =
      o.max_render.count() > 0 ? Clock::now() + o.max_render : Clock::time_point::max();
  // A trial of another method for auto's still gets twice the fastest measured (at least 50 ms):
  // one far slower (shear-warp's per-sample path on a lit two-channel scene: 10 s where slices2d
  // takes 0.3) is stopped, remembered as too slow, and the still drawn by the next choice.
  const auto trial_deadline =
      choice.trial ? Clock::now() + std::chrono::microseconds(static_cast<std::int64_t>(
                                        1000 * std::max(2 * choice.best_ms, 50.0)))
                   : Clock::time_point::max();
  // Polled by the renderer's threads at once (the reference's rows, shear-warp's bands), and by
  // the GL methods between the pieces of their draws (gl::draw_in_pieces).
  std::atomic<bool> abandoned = false, late = false, cut = false;
  p.params.cancelled = [&] {
    if (o.abandoned && o.abandoned()) abandoned = true;
    const auto now = Clock::now();
    if (now > deadline) late = true;
    if (now > trial_deadline) cut = true;
    return abandoned || late || cut;
  };
  // A still is drawn to the scene's error target, checked by reference rays (a method whose
  // picture fails it is not shown: the next one draws it); a motion frame to its budget. A heavy
  // still is drawn at its method's own full quality, unchecked: a lit two-channel 4096² slices2d
  // still drawn on a rung took 6.5 s to stop at a 2 s limit (against 2.5 s at full quality), and
  // llvmpipe's one rasterizer held another session's 64² frames behind it.
  RenderResult r;
  std::optional<target::Estimate> estimate;
  bool full_quality = true;  // drawn at the method's own full quality (not a rung below it)
  double still_ms = 0;
  const ReferenceRenderer* reference = ws.reference();
  if (reference && !o.motion && !in.partial && method != "reference" && !heavy_frame(s, o)) {
    const target::Methods methods{
        [&](const std::string& m) -> Renderer& { return ws.renderer(m); },
        [&](const std::string& m) {
          return scene_class(s, p.params) + "|" + m + "|" + std::to_string(s.scene.render.target_db);
        }};
    target::Drawn d = target::draw(methods, method, *reference, input, p.params,
                                   s.scene.render.target_db, search_);
    r = std::move(d.result);
    still_ms = r.render_ms + d.estimate.ms;
    r.render_ms = d.total_ms;
    // A still stopped early keeps its method's name: a cut trial is observed as that method's.
    // One drawn whole is shown even where the limit passed meanwhile (its estimate unmade), but
    // not an auto trial whose check was cut (an unchecked trial is the method not measured).
    const bool trial_cut = !d.checked && cut && !late && !abandoned;
    if (!d.stopped && !trial_cut) {
      if (d.checked) estimate = d.estimate;
      full_quality = d.full_quality, method = d.method;
      late = cut = abandoned = false;
    }
  } else {
    r = renderer.render(input, p.params);
    still_ms = r.render_ms;
  }
  if (cut && !late && !abandoned) {
    still_chooser_.observe(still_class, method, autoselect::SceneChooser::kTooSlow);
    return render(ws, s, o);
  }
  if (late)
    throw UserError("frame_timeout", "render",
                    "the frame took longer than the server's limit (--max-frame-ms " +
                        std::to_string(o.max_render.count()) +
                        "): lower image.width/height, render.slices or raise render.step");
  if (abandoned) throw UserError("cancelled", "connection", "the client left before the frame");

  auto frame = std::make_shared<frames::Frame>();
  const auto t0 = Clock::now();
  const bool scaled = o.upscale && (p.params.width != w || p.params.height != h);
  Image image = scaled ? resize_bilinear(r.image, w, h) : std::move(r.image);
  const double upscale_ms = ms_since(t0);
  // Scale bar, axes and box at the output size (part of the key: the scene's image spec).
  Box drawn_box = scene_channel(s).box();
  if (const auto& part = s.volume->part)
    drawn_box = {part->whole.lo - part->origin, part->whole.hi - part->origin};
  overlay::draw(image, p.params.camera, drawn_box, s.volume->unit,
                {o.image.scale_bar, o.image.axes, o.image.box});
  frame->bytes = encode(image, o.image);
  frame->encode_ms = ms_since(t0);
  frame->content_type = o.image.format == protocol::ImageFormat::png ? "image/png" : "image/jpeg";
  frame->etag = frames::etag_for(in.partial ? p.key + "|partial" : p.key);
  frame->method = method;
  frame->motion = o.motion;
  frame->width = image.width;
  frame->height = image.height;
  frame->slices = r.slices;
  frame->scale = p.quality.scale;
  frame->render_ms = r.render_ms;
  frame->readback_ms = r.readback_ms;
  frame->chain_ms = chain_ms;
  frame->partial = in.partial;
  if (estimate) frame->estimated_db = estimate->db;
  if (s.volume->level_count() > 1) frame->level = s.volume->level;

  // Stills of a calibrated auto only: the calibration's choice draws a class's first still.
  // (what its shown render and estimate took: the first still of a class also climbs the ladder)
  // A method whose best stayed short of the target is not auto's while another meets it.
  const bool short_of_target =
      estimate && estimate->db < s.scene.render.target_db - target::Search::kGuardDb;
  if (auto_still && calibrated && !in.partial)
    still_chooser_.observe(still_class, method,
                           short_of_target ? autoselect::SceneChooser::kTooSlow : still_ms);
  const double render_mp = p.params.width * static_cast<double>(p.params.height) * 1e-6;
  // Only a still at the method's own full quality says what that is (not a rung below it).
  if (!o.motion && s.scene.render.slices == 0 && !in.partial && full_quality &&
      method != "reference")
    models_.observe_full(p.model_key, p.axis, r.slices);
  // A partial frame's draw includes uploading its new field: not the cost of the view.
  if (!in.partial)
    models_.observe(
        p.model_key, format_name(o.image.format),
        {r.slices, render_mp, image.width * static_cast<double>(image.height) * 1e-6,
         r.render_ms - r.readback_ms,
         r.readback_ms, upscale_ms, frame->encode_ms - upscale_ms});
  const prometheus::Labels labels = {{"method", method}, {"mode", o.motion ? "motion" : "still"}};
  metrics_.add("ivie_frames_total", labels);
  metrics_.observe("ivie_frame_render_seconds", labels, r.render_ms * 1e-3);
  metrics_.observe("ivie_frame_encode_seconds", {{"format", format_name(o.image.format)}},
                   frame->encode_ms * 1e-3);
  metrics_.observe("ivie_frame_chain_seconds", {}, chain_ms * 1e-3);
  // A partial frame is not what this key shows once the whole chain output is ready.
  if (!in.partial) cache_.insert(p.key, frame);
  return frame;
}

template <class T>
std::shared_ptr<const T> FrameService::Recent<T>::get(const std::string& key,
                                                      const std::function<T()>& make) {
  {
    const std::lock_guard lock(mutex);
    for (const auto& [k, v] : items)
      if (k == key) return v;
  }
  // Computed outside the lock: another histogram request need not wait for this one.
  auto v = std::make_shared<const T>(make());
  const std::lock_guard lock(mutex);
  items.emplace_front(key, v);
  if (items.size() > 8) items.pop_back();
  return v;
}

std::vector<std::uint64_t> FrameService::histogram(const Field& f, int bins, const PointMap& map) {
  std::string key = std::to_string(f.id) + "|" + std::to_string(bins);
  if (!map.identity()) key += "|" + nlohmann::json({map.lo, map.hi, map.table}).dump();
  return *histograms_.get(key, [&] {
    const auto [lo, hi] = mapped_range(f, map);
    return pipeline::histogram(f, bins, lo, hi, map);
  });
}

nlohmann::json FrameService::boundary_histogram(const Field& f,
                                                const filters::BoundaryOptions& options,
                                                const std::vector<double>& sigmas) {
  nlohmann::json key = {f.id, filters::to_json(options), sigmas};
  return *boundary_.get(key.dump(), [&] {
    nlohmann::json out = {{"options", filters::to_json(options)}};
    if (sigmas.empty()) {
      out.update(filters::to_json(filters::boundary_histogram(f, options)));
      return out;
    }
    // Several scales: the first is also the answer's top level (what a single-scale client reads).
    nlohmann::json scales = nlohmann::json::array();
    for (const auto& h : filters::boundary_histograms(f, options, sigmas))
      scales.push_back(filters::to_json(h));
    out.update(scales.at(0));
    out["scales"] = scales;
    return out;
  });
}

Image resize_bilinear(const Image& src, int w, int h) {
  // Fixed point (8 fractional bits) with the column taps computed once: it runs on every
  // reduced-resolution motion frame, at the output size.
  struct Tap {
    int i0, i1, t;  // source indices and the weight of i1 in 1/256
  };
  auto taps = [](int n_out, int n_in) {
    std::vector<Tap> out(static_cast<std::size_t>(n_out));
    const double s = static_cast<double>(n_in) / n_out;
    for (int x = 0; x < n_out; ++x) {
      const double f = std::clamp((x + 0.5) * s - 0.5, 0.0, n_in - 1.0);
      const int i0 = std::min(static_cast<int>(f), n_in - 1);
      out[static_cast<std::size_t>(x)] = {i0, std::min(i0 + 1, n_in - 1),
                                          static_cast<int>(std::lround((f - i0) * 256))};
    }
    return out;
  };
  const auto cols = taps(w, src.width), rows = taps(h, src.height);
  Image out(w, h);
  for (int y = 0; y < h; ++y) {
    const Tap& r = rows[static_cast<std::size_t>(y)];
    const std::uint8_t* top = src.pixel(0, r.i0);
    const std::uint8_t* bottom = src.pixel(0, r.i1);
    std::uint8_t* o = out.pixel(0, y);
    for (const Tap& c : cols) {
      const int a0 = c.i0 * 4, a1 = c.i1 * 4;
      for (int k = 0; k < 4; ++k) {
        const int t = top[a0 + k] * (256 - c.t) + top[a1 + k] * c.t;
        const int b = bottom[a0 + k] * (256 - c.t) + bottom[a1 + k] * c.t;
        *o++ = static_cast<std::uint8_t>((t * (256 - r.t) + b * r.t + 32768) >> 16);
      }
    }
  }
  return out;
}

namespace {
template <class T>
void count_into(std::span<const T> samples, std::vector<std::uint64_t>& counts, double lo,
                double hi, const PointMap& map) {
  const double n = static_cast<double>(counts.size());
  const double scale = hi > lo ? n / (hi - lo) : 0.0;
  const auto last = static_cast<std::int64_t>(counts.size()) - 1;
  for (const T v : samples) {
    if constexpr (std::is_floating_point_v<T>)
      if (!std::isfinite(v)) continue;  // not in any bin: Field::nonfinite counts them
    const auto b = static_cast<std::int64_t>((map(static_cast<double>(v)) - lo) * scale);
    ++counts[static_cast<std::size_t>(std::clamp<std::int64_t>(b, 0, last))];
  }
}
}  // namespace

std::vector<std::uint64_t> histogram(const Field& f, int bins, double lo, double hi,
                                     const PointMap& map) {
  std::vector<std::uint64_t> counts(static_cast<std::size_t>(std::max(bins, 1)), 0);
  switch (f.type) {
    case SampleType::uint8:
      count_into(f.samples<std::uint8_t>(), counts, lo, hi, map);
      break;
    case SampleType::uint16:
      count_into(f.samples<std::uint16_t>(), counts, lo, hi, map);
      break;
    case SampleType::float32:
      count_into(f.samples<float>(), counts, lo, hi, map);
      break;
  }
  return counts;
}

}  // namespace ivie::pipeline
