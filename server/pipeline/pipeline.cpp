// Frame planning, rendering, encoding and caching. Depends on: server modules, protocol,
// renderer/{imageio,reference}.
#include "server/pipeline/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <mutex>

#include "renderer/core/errors.h"
#include "renderer/imageio/imageio.h"
#include "renderer/reference/reference.h"

namespace ivie::pipeline {

namespace {
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// The slice count of full quality: one slice per voxel along the axis the view looks down most.
int full_slices(const Field& f, const Camera& c) {
  const glm::dvec3 forward = glm::abs(c.center - c.eye);
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (forward[a] > forward[axis]) axis = a;
  return static_cast<int>(f.dims[static_cast<std::size_t>(axis)]);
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

const char* format_name(protocol::ImageFormat f) { return f == protocol::ImageFormat::png ? "png" : "jpeg"; }
}  // namespace

ChainRunner evaluator_runner(std::shared_ptr<filters::ChainEvaluator> evaluator) {
  struct Gradients {
    std::mutex mutex;
    std::deque<std::pair<std::uint64_t, std::shared_ptr<const Field>>> recent;  // newest first
  };
  auto gradients = std::make_shared<Gradients>();
  return [evaluator, gradients](const Volume& volume, int channel, const filters::Chain& chain, bool need_gradient) {
    filters::ChainOutput out = evaluator->evaluate(chain, volume.channels.at(static_cast<std::size_t>(channel)));
    Filtered f{out.field, out.point_map, nullptr, 0.0};
    for (const auto& t : out.timings) f.ms += t.ms;
    if (!need_gradient) return f;
    const std::lock_guard lock(gradients->mutex);
    for (const auto& [id, g] : gradients->recent)
      if (id == out.field->id) f.gradient = g;
    if (!f.gradient) {
      const auto t0 = Clock::now();
      f.gradient = filters::gradient_magnitude(*out.field);
      f.ms += ms_since(t0);
      gradients->recent.emplace_front(out.field->id, f.gradient);
      if (gradients->recent.size() > 4) gradients->recent.pop_back();
    }
    return f;
  };
}

const Field& scene_channel(const session::Snapshot& s) {
  const int c = s.scene.volume.channel;
  if (c < 0 || c >= s.volume->channel_count())
    throw field_error("volume.channel", "the volume has " + std::to_string(s.volume->channel_count()) +
                                            " channel(s); channel " + std::to_string(c) + " does not exist");
  return s.volume->channel(c);
}

FrameService::FrameService(ChainRunner chain, std::size_t cache_bytes, prometheus::Registry& metrics)
    : chain_(std::move(chain)), cache_(cache_bytes), metrics_(metrics) {
  metrics_.counter("ivie_frames_total", "Frames rendered, by method and mode (motion or still)");
  metrics_.histogram("ivie_frame_render_seconds", "Render time of a frame, readback included",
                     {0.005, 0.01, 0.02, 0.033, 0.05, 0.1, 0.2, 0.5, 1, 2, 5});
  metrics_.histogram("ivie_frame_encode_seconds", "Encode time of a frame",
                     {0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2});
  metrics_.histogram("ivie_frame_chain_seconds", "Chain evaluation time of a frame (0 when cached)",
                     {0.001, 0.01, 0.1, 1, 10});
}

FrameService::Plan FrameService::plan(const session::Snapshot& s, const FrameOptions& o) const {
  const Field& f = scene_channel(s);
  Plan p;
  // The box ivie-render gives render_params(): a session's frame is ivie-render's image.
  p.params = protocol::render_params(s.scene, f.box());
  p.params.width = o.image.width;
  p.params.height = o.image.height;
  const std::string& method = s.scene.render.method;
  p.model_key = method + "|" + s.volume->name + "|" + std::to_string(s.scene.volume.channel);
  const int full = full_slices(f, p.params.camera);
  if (o.motion) {
    p.quality = models_.choose(p.model_key, format_name(o.image.format), s.settings.motion_budget_ms, full,
                               o.image.width, o.image.height);
    if (s.scene.render.slices > 0) p.quality.slices = std::min(p.quality.slices, s.scene.render.slices);
  } else {
    p.quality = {s.scene.render.slices, 1.0};
  }
  apply_slices(method, p.params, p.quality.slices, full);
  protocol::Scene shown = s.scene;
  shown.image = o.image;
  p.key = protocol::to_json(shown).dump() + "|field " + std::to_string(f.id) + "|" +
          (o.motion ? "motion " + std::to_string(p.quality.slices) + " " + std::to_string(p.quality.scale)
                    : "still");
  return p;
}

std::string FrameService::key(const session::Snapshot& s, const FrameOptions& o) const { return plan(s, o).key; }

pool::FramePtr FrameService::cached(const std::string& key) { return cache_.find(key); }

Filtered FrameService::filtered(const session::Snapshot& s) const {
  scene_channel(s);
  return chain_(*s.volume, s.scene.volume.channel, s.scene.chain, s.scene.render.mode == Mode::boundary);
}

pool::FramePtr FrameService::render(pool::Workspace& ws, const session::Snapshot& s, const FrameOptions& o) {
  Plan p = plan(s, o);
  if (auto hit = cache_.find(p.key)) return hit;
  const std::string& method = s.scene.render.method;
  Renderer& renderer = ws.renderer(method);  // first: a method this thread cannot run fails fast

  const Filtered in = filtered(s);
  p.params.point_map = in.point_map;
  const int w = o.image.width, h = o.image.height;
  p.params.width = std::max(1, static_cast<int>(std::lround(w * p.quality.scale)));
  p.params.height = std::max(1, static_cast<int>(std::lround(h * p.quality.scale)));
  RenderResult r = renderer.render(RenderInput{in.field, in.gradient}, p.params);

  const auto t0 = Clock::now();
  const Image image = p.params.width == w && p.params.height == h ? std::move(r.image)
                                                                   : resize_bilinear(r.image, w, h);
  auto frame = std::make_shared<frames::Frame>();
  frame->bytes = encode(image, o.image);
  frame->encode_ms = ms_since(t0);
  frame->content_type = o.image.format == protocol::ImageFormat::png ? "image/png" : "image/jpeg";
  frame->etag = frames::etag_for(p.key);
  frame->method = method;
  frame->motion = o.motion;
  frame->width = w;
  frame->height = h;
  frame->slices = r.slices;
  frame->scale = p.quality.scale;
  frame->render_ms = r.render_ms;
  frame->readback_ms = r.readback_ms;
  frame->chain_ms = in.ms;

  const double render_mp = p.params.width * static_cast<double>(p.params.height) * 1e-6;
  models_.observe_render(p.model_key, r.slices, render_mp, r.render_ms);
  models_.observe_encode(format_name(o.image.format), w * static_cast<double>(h) * 1e-6, frame->encode_ms);
  const prometheus::Labels labels = {{"method", method}, {"mode", o.motion ? "motion" : "still"}};
  metrics_.add("ivie_frames_total", labels);
  metrics_.observe("ivie_frame_render_seconds", labels, r.render_ms * 1e-3);
  metrics_.observe("ivie_frame_encode_seconds", {{"format", format_name(o.image.format)}}, frame->encode_ms * 1e-3);
  metrics_.observe("ivie_frame_chain_seconds", {}, in.ms * 1e-3);
  cache_.insert(p.key, frame);
  return frame;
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
      out[static_cast<std::size_t>(x)] = {i0, std::min(i0 + 1, n_in - 1), static_cast<int>(std::lround((f - i0) * 256))};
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
void count_into(std::span<const T> samples, std::vector<std::uint64_t>& counts, double lo, double hi) {
  const double n = static_cast<double>(counts.size());
  const double scale = hi > lo ? n / (hi - lo) : 0.0;
  const auto last = static_cast<std::int64_t>(counts.size()) - 1;
  for (const T v : samples) {
    const auto b = static_cast<std::int64_t>((static_cast<double>(v) - lo) * scale);
    ++counts[static_cast<std::size_t>(std::clamp<std::int64_t>(b, 0, last))];
  }
}
}  // namespace

std::vector<std::uint64_t> histogram(const Field& f, int bins, double lo, double hi) {
  std::vector<std::uint64_t> counts(static_cast<std::size_t>(std::max(bins, 1)), 0);
  switch (f.type) {
    case SampleType::uint8: count_into(f.samples<std::uint8_t>(), counts, lo, hi); break;
    case SampleType::uint16: count_into(f.samples<std::uint16_t>(), counts, lo, hi); break;
    case SampleType::float32: count_into(f.samples<float>(), counts, lo, hi); break;
  }
  return counts;
}

}  // namespace ivie::pipeline
