// Issue 20's large-volume figures, at the size this machine's disk and time allow: a generated
// 2-channel uint16 OME-Zarr pyramid (structure at every scale), served by an in-process
// ivie-server whose memory budget holds a coarse level only. Times the cold open's first frame,
// motion at 1280x800 (33 ms budget), a wide still, and a zoomed-in still cold (its finer region
// read) and warm (the region cached), each with the level drawn; the zoomed still's PSNR against
// the reference drawn on that same level and region; resident memory against the budget.
//   bench_levels [--size N] [--budget MIB] [--store DIR]   (1024, 512, /tmp/ivie_levels_N.ome.zarr;
//   an existing store is reused)
// Depends on: server/{http,methods,pipeline}, renderer/{zarr (writer),filters,imageio,metrics}.
#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "renderer/filters/evaluator.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/zarr/writer.h"
#include "server/http/app.h"
#include "server/methods/methods.h"

using namespace ivie;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Resident and peak resident memory of this process, MiB (/proc/self/status).
std::pair<double, double> rss_mib() {
  std::ifstream in("/proc/self/status");
  double rss = 0, peak = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) rss = std::stod(line.substr(6)) / 1024;
    if (line.rfind("VmHWM:", 0) == 0) peak = std::stod(line.substr(6)) / 1024;
  }
  return {rss, peak};
}

// Channel 0: blobs of sigma 1.5 voxels on a 16-voxel grid (what only level 0 resolves) inside a
// sphere; channel 1: blobs of sigma 12 on a 128-voxel grid (seen at every level).
void generate(const std::string& path, std::int64_t n) {
  zarr::PyramidSpec spec;
  spec.dims = {n, n, n};
  spec.channels = 2;
  spec.unit = "micrometer";
  spec.spacing = {0.2, 0.2, 0.2};
  zarr::PyramidWriter writer(path, spec);
  const auto table = [](int period, double sigma) {
    std::vector<double> g(static_cast<std::size_t>(period));
    for (int i = 0; i < period; ++i) {
      const double d = i - period / 2;
      g[static_cast<std::size_t>(i)] = std::exp(-0.5 * d * d / (sigma * sigma));
    }
    return g;
  };
  const auto fine = table(16, 1.5), coarse = table(128, 12);
  std::vector<std::uint16_t> plane(static_cast<std::size_t>(n * n));
  const double c = 0.5 * static_cast<double>(n - 1), r2 = 0.2 * static_cast<double>(n * n);
  for (std::int64_t z = 0; z < n; ++z) {
    for (int ch = 0; ch < 2; ++ch) {
      const auto& g = ch == 0 ? fine : coarse;
      const auto period = static_cast<std::int64_t>(g.size());
      const double gz = g[static_cast<std::size_t>(z % period)];
      for (std::int64_t y = 0; y < n; ++y) {
        const double gyz = gz * g[static_cast<std::size_t>(y % period)];
        const double dy = static_cast<double>(y) - c, dz = static_cast<double>(z) - c;
        const double dyz = dy * dy + dz * dz;
        for (std::int64_t x = 0; x < n; ++x) {
          const double dx = static_cast<double>(x) - c;
          const bool inside = ch == 1 || dyz + dx * dx < r2;
          plane[static_cast<std::size_t>(y * n + x)] = static_cast<std::uint16_t>(
              inside ? 40000 * gyz * g[static_cast<std::size_t>(x % period)] : 0);
        }
      }
      writer.write_plane(0, ch, z, std::as_bytes(std::span(plane)));
    }
    if (z % 128 == 127) std::fprintf(stderr, "bench_levels: generated %lld of %lld planes\n",
                                     static_cast<long long>(z + 1), static_cast<long long>(n));
  }
  writer.finish();
}

http::Services services() {
  auto calibration = std::make_shared<autoselect::BackgroundCalibration>(gl::Backend::automatic);
  return {store::default_source(), methods::workspace_factory(gl::Backend::automatic, 0, calibration),
          pipeline::evaluator_runner(std::make_shared<filters::ChainEvaluator>(std::size_t{128} << 20)),
          calibration};
}

struct Answer {
  double ms = 0;
  std::string level, method, db;
  double render_ms = 0, scale = 1;
  Image image;
};

Answer frame(httplib::Client& c, const std::string& sess, const std::string& query, const json& patch) {
  const auto t0 = Clock::now();
  auto r = c.Post(sess + "/frame?" + query, patch.dump(), "application/json");
  Answer a;
  a.ms = ms_since(t0);
  if (!r || r->status != 200) throw std::runtime_error("frame: " + (r ? r->body : std::string("no answer")));
  a.level = r->get_header_value("X-Ivie-Level");
  a.method = r->get_header_value("X-Ivie-Method");
  a.db = r->get_header_value("X-Ivie-Estimated-Db");
  a.render_ms = std::stod(r->get_header_value("X-Ivie-Render-Ms"));
  a.scale = std::stod(r->get_header_value("X-Ivie-Scale"));
  const std::span<const std::uint8_t> bytes(reinterpret_cast<const std::uint8_t*>(r->body.data()), r->body.size());
  a.image = r->get_header_value("Content-Type") == "image/png" ? imageio::decode_png(bytes) : imageio::decode_jpeg(bytes);
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  std::int64_t n = 1024;
  std::size_t budget_mib = 512;
  std::string store;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--size") n = std::atoll(argv[i + 1]);
    if (flag == "--budget") budget_mib = static_cast<std::size_t>(std::atoll(argv[i + 1]));
    if (flag == "--store") store = argv[i + 1];
  }
  if (store.empty()) store = "/tmp/ivie_levels_" + std::to_string(n) + ".ome.zarr";
  const auto g0 = Clock::now();
  const bool made = !std::filesystem::exists(store);
  if (made) generate(store, n);
  const double generate_s = ms_since(g0) / 1000;

  http::Options o;
  o.port = 0;
  o.log_requests = false;
  o.data_root = std::filesystem::path(store).parent_path();
  o.memory_budget = budget_mib << 20;
  http::App app(o, services());
  const int port = app.bind();
  std::thread serving([&] { app.serve(); });
  httplib::Client c("127.0.0.1", port);
  c.set_keep_alive(true);
  c.set_tcp_nodelay(true);  // a POST is headers then body: no 40 ms Nagle/delayed-ACK stall
  c.set_read_timeout(300, 0);
  for (int i = 0; i < 600; ++i) {  // auto's calibration first: it would share the cores
    auto h = c.Get("/healthz");
    if (h && json::parse(h->body).value("auto", json::object()).value("state", "") == "ready") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  const json colormap = {{3000, 0, 0, 0, 0}, {30000, 1, 0.9, 0.6, 0.3}};
  const json doc = {
      {"volume", {{"path", std::filesystem::path(store).filename().string()}}},
      {"channels",
       {{{"channel", 0}, {"colormap", {{3000, 0, 0, 0, 0}, {30000, 1, 0.3, 0.9, 0.3}}}},
        {{"channel", 1}, {"colormap", {{3000, 0, 0, 0, 0}, {30000, 0.2, 1, 0.4, 0.05}}}}}},
      {"image", {{"width", 1280}, {"height", 800}, {"quality", 85}}},
      {"camera", {{"azimuth_deg", 30}, {"elevation_deg", 20}, {"zoom", 1.0}}},
      {"session", {{"motion_budget_ms", 33}}}};
  const auto t0 = Clock::now();
  auto r = c.Post("/api/v1/sessions", doc.dump(), "application/json");
  if (!r || r->status != 201) throw std::runtime_error("session: " + (r ? r->body : std::string("no answer")));
  const std::string sess = "/api/v1/sessions/" + json::parse(r->body)["id"].get<std::string>();
  const Answer first = frame(c, sess, "motion=1", json::object());
  const double cold_ms = ms_since(t0);
  std::vector<double> motion, motion_render, motion_scale;
  std::string motion_level;
  const auto m0 = Clock::now();
  for (int i = 1; i <= 30; ++i) {
    // At the render size, as the web client asks (it scales the frame up itself).
    const Answer a = frame(c, sess, "motion=1&upscale=0", {{"camera", {{"azimuth_deg", 30 + 3 * i}}}});
    motion.push_back(a.ms);
    motion_render.push_back(a.render_ms);
    motion_scale.push_back(a.scale);
    motion_level = a.level;
  }
  const double fps = 30 / (ms_since(m0) / 1000);
  const Answer wide = frame(c, sess, "motion=0&format=png", json::object());
  // Zoomed 16x into the centre, face on, clipped to the middle quarter in depth: about 1/50 of
  // the volume (zoom 1 frames the box's bounding sphere, 3.6x the box's height; a region's box is
  // axis-aligned: an oblique column through the whole depth spans most of the volume's box, and
  // its still draws a coarser level).
  const double extent = 0.2 * static_cast<double>(n - 1);
  const json zoom = {{"camera", {{"azimuth_deg", 0}, {"elevation_deg", 0}, {"zoom", 16.0}}},
                     {"clip", {{"box", {{0, 0, 0.375 * extent}, {extent, extent, 0.625 * extent}}}}}};
  const Answer zoom_cold = frame(c, sess, "motion=0&format=png", zoom);
  json recolour = zoom;  // another colour map: drawn again, its region cached
  recolour["channels"] = doc["channels"];
  recolour["channels"][0]["colormap"][1][4] = 0.31;
  // Warm: the median of three more colour maps (auto's first stills of a new scene class may try
  // another method).
  std::vector<double> warm_ms;
  Answer zoom_warm;
  for (const double a : {0.31, 0.32, 0.33}) {
    recolour["channels"][0]["colormap"][1][4] = a;
    zoom_warm = frame(c, sess, "motion=0&format=png", recolour);
    warm_ms.push_back(zoom_warm.ms);
  }
  // The check against the reference on a smaller image (the CPU reference of the 1280x800 view
  // would take minutes): 320x200 zoomed 64x, the same pixel footprint as 1280x800 at 16x.
  json small = recolour;
  small["image"] = {{"width", 320}, {"height", 200}};
  small["camera"]["zoom"] = 64.0;
  const Answer check = frame(c, sess, "motion=0&format=png", small);
  json reference = small;
  reference["render"] = {{"method", "reference"}};
  const Answer ref = frame(c, sess, "motion=0&format=png", reference);
  const auto [rss, peak] = rss_mib();
  app.stop();
  serving.join();

  std::printf("generated %lld^3 x 2 channels uint16 OME-Zarr v0.5 (%s)%s; server --memory-budget %zuM; "
              "1280x800, 2 channels (motion JPEG q85, stills PNG)\n",
              static_cast<long long>(n), store.c_str(),
              made ? (" in " + std::to_string(std::lround(generate_s)) + " s").c_str() : ", reused", budget_mib);
  std::printf("zoomed stills: face on, clipped to the middle quarter in depth\n");
  std::printf("%-32s %10s %6s %-10s %8s\n", "frame", "ms", "level", "method", "est_dB");
  const auto row = [](const char* what, double ms, const Answer& a) {
    std::printf("%-32s %10.1f %6s %-10s %8s\n", what, ms, a.level.c_str(), a.method.c_str(), a.db.c_str());
  };
  row("cold open: first motion frame", cold_ms, first);
  std::printf("%-32s %10.1f %6s %-10s %8s   (%.1f fps, budget 33 ms; render %.1f ms at scale %.2f)\n",
              "motion (median of 30)", median(motion), motion_level.c_str(), "", "", fps, median(motion_render),
              median(motion_scale));
  row("wide still", wide.ms, wide);
  row("zoomed 16x still, cold", zoom_cold.ms, zoom_cold);
  row("zoomed 16x still, warm", median(warm_ms), zoom_warm);
  row("320x200 zoomed 64x still", check.ms, check);
  row("320x200 zoomed 64x, reference", ref.ms, ref);
  std::printf("320x200 zoomed still against the reference on the same level and region: %.2f dB\n",
              metrics::psnr(check.image, ref.image));
  std::printf("resident memory: %.0f MiB now, %.0f MiB peak (budget %zu MiB; the process includes the generator's "
              "buffers when it generated)\n",
              rss, peak, budget_mib);
  return 0;
}
