// Frames per second of one session over HTTP (a real ivie-server in this process, a real
// client), motion and still, with each frame's time split into render (readback included),
// readback, encode and the rest (HTTP, queueing, chain look-up); then the aggregate rate of two
// sessions with 1 and 2 render threads. Prints a table and CSV. `--window [frames]`: issue 10's
// window-size targets (1280x800 and 512x512, drags as the web client sends them, then release).
// Depends on: server/{http,methods,store,pipeline}, renderer/{reference (synthetic volume),filters}.
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "renderer/filters/evaluator.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/volume/synthetic.h"
#include "server/http/app.h"
#include "server/methods/methods.h"
#include "server/pipeline/pipeline.h"

using namespace ivie;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// The real services, except that "demo" is a 256x256x64 synthetic fluorescence stack.
http::Services services() {
  store::VolumeSource src = store::default_source();
  src.demo = [] {
    Volume v;
    v.name = "synthetic-256x256x64";
    v.channels.push_back(synthetic_fluorescence({256, 256, 64}, {1, 1, 1}, 4000));
    return v;
  };
  auto calibration = std::make_shared<autoselect::BackgroundCalibration>(gl::Backend::automatic);
  return {src, methods::workspace_factory(gl::Backend::automatic, 0, calibration),
          pipeline::evaluator_runner(std::make_shared<filters::ChainEvaluator>(std::size_t{512} << 20)),
          calibration};
}

// An ivie-server serving on a free loopback port until it goes out of scope.
struct LocalServer {
  http::App app;
  int port;
  std::thread thread;
  explicit LocalServer(int render_threads = 0) : app(options(render_threads), services()), port(app.bind()) {
    thread = std::thread([this] { app.serve(); });
  }
  ~LocalServer() {
    app.stop();
    thread.join();
  }
  static http::Options options(int render_threads) {
    http::Options o;
    o.port = 0;
    o.log_requests = false;
    o.data_root = IVIE_SHARED_DATA;
    if (render_threads > 0) o.render_threads = render_threads;
    return o;
  }
};

struct Row {
  std::string volume, mode;
  double fps, total, render, readback, encode, http;
  int slices;
  double scale;
};

// `frames` frames of one session; each motion frame follows a PATCH of the azimuth (a new view:
// no cache), as a drag does; still frames too change the view (else the cache answers).
Row run_session(httplib::Client& c, const std::string& volume, const json& colormap, bool motion, int frames) {
  json doc = {{"volume", {{"path", volume}}},
              {"transfer", {{"colormap", colormap}}},
              {"image", {{"width", 512}, {"height", 512}, {"quality", 85}}}};
  auto r = c.Post("/api/v1/sessions", doc.dump(), "application/json");
  if (!r || r->status != 201) throw std::runtime_error("session: " + (r ? r->body : std::string("no answer")));
  const std::string sess = "/api/v1/sessions/" + json::parse(r->body)["id"].get<std::string>();
  std::vector<double> total, render, readback, encode, http, slices, scale;
  for (int i = 0; i < frames + 3; ++i) {
    c.Patch(sess, json{{"camera", {{"azimuth_deg", 30 + 2 * i}}}}.dump(), "application/json");
    const auto t0 = Clock::now();
    auto f = c.Get(sess + "/frame?motion=" + std::string(motion ? "1" : "0"));
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (!f || f->status != 200) throw std::runtime_error("frame: " + (f ? f->body : std::string("no answer")));
    if (i < 3) continue;  // warm-up: texture uploads, the cost model's first points
    const double rm = std::stod(f->get_header_value("X-Ivie-Render-Ms"));
    const double em = std::stod(f->get_header_value("X-Ivie-Encode-Ms"));
    total.push_back(ms);
    render.push_back(rm);
    readback.push_back(std::stod(f->get_header_value("X-Ivie-Readback-Ms")));
    encode.push_back(em);
    http.push_back(ms - rm - em);
    slices.push_back(std::stod(f->get_header_value("X-Ivie-Slices")));
    scale.push_back(std::stod(f->get_header_value("X-Ivie-Scale")));
  }
  c.Delete(sess);
  const double t = median(total);
  return {volume, motion ? "motion" : "still", 1000.0 / t, t, median(render), median(readback), median(encode),
          median(http), static_cast<int>(median(slices)), median(scale)};
}

// Frames per second of two sessions dragging at once (each its own client thread).
double two_sessions(int threads, const std::string& volume, const json& colormap, int frames) {
  LocalServer server(threads);
  const int port = server.port;
  {
    // Load the volume before the clock starts: the rate is of frames, not of a load.
    httplib::Client c("127.0.0.1", port);
    auto r = c.Post("/api/v1/sessions", json{{"volume", {{"path", volume}}}}.dump(), "application/json");
    c.Delete("/api/v1/sessions/" + json::parse(r->body)["id"].get<std::string>());
  }
  const auto t0 = Clock::now();
  std::vector<std::thread> users;
  for (int u = 0; u < 2; ++u)
    users.emplace_back([&] {
      httplib::Client c("127.0.0.1", port);
      c.set_keep_alive(true);
      run_session(c, volume, colormap, true, frames);
    });
  for (auto& t : users) t.join();
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  return 2.0 * (frames + 3) / s;
}

// Issue 10's window-size targets: one session dragging as the web client does (one round trip per
// motion frame, POST .../frame with the camera patch, two requests in flight), then releasing.
struct WindowRow {
  std::string volume, method;
  int width, height;
  bool render_size;  // motion frames asked with upscale=0, as the web client asks them
  double budget, fps, scale, motion_ms, render_ms, encode_ms, psnr_vs_still, first_ms, still_ms, last_still_ms;
};

WindowRow drag_and_release(int port, const std::string& volume, const json& colormap, const std::string& method,
                           int width, int height, double budget, int frames, bool render_size) {
  httplib::Client c("127.0.0.1", port);
  c.set_keep_alive(true);
  c.set_read_timeout(120, 0);
  json doc = {{"volume", {{"path", volume}}},
              {"transfer", {{"colormap", colormap}}},
              {"render", {{"method", method}}},
              {"image", {{"width", width}, {"height", height}, {"quality", 85}}},
              {"session", {{"motion_budget_ms", budget}}}};
  auto r = c.Post("/api/v1/sessions", doc.dump(), "application/json");
  if (!r || r->status != 201) throw std::runtime_error("session: " + (r ? r->body : std::string("no answer")));
  const std::string sess = "/api/v1/sessions/" + json::parse(r->body)["id"].get<std::string>();
  // Each run starts from views no earlier run drew: the frame cache is shared by sessions, and a
  // still it holds is no measurement.
  static std::atomic<int> runs{0};
  std::atomic<int> next{1000 * runs++};
  std::mutex mutex;
  std::vector<double> scale, motion_ms, render_ms, encode_ms, first_ms, still_ms, psnr;
  std::string last_motion;
  double fps_sum = 0;
  // Five: auto's first stills of a scene try the other methods (autoselect::SceneChooser), the
  // last shows its settled choice.
  const int drags = 5;
  for (int d = 0; d < drags; ++d) {
    // Two requests in flight, each thread posting the next camera as soon as its frame is back.
    const int first = next.load();
    const auto t0 = Clock::now();
    std::vector<std::thread> flight;
    for (int k = 0; k < 2; ++k)
      flight.emplace_back([&] {
        httplib::Client cc("127.0.0.1", port);
        cc.set_keep_alive(true);
        cc.set_tcp_nodelay(true);  // a POST is headers then body: no 40 ms Nagle/delayed-ACK stall
        cc.set_read_timeout(120, 0);
        for (int i; (i = next.fetch_add(1) + 1) <= first + frames + 2;) {
          const json patch = {{"camera", {{"azimuth_deg", 30 + 1.5 * (i % 1000) + 0.1 * (i / 1000)},
                                           {"elevation_deg", 20}}}};
          const httplib::Headers h = {{"X-Ivie-Seq", std::to_string(i)}};
          const auto s0 = Clock::now();
          auto f = cc.Post(sess + (render_size ? "/frame?motion=1&upscale=0" : "/frame?motion=1"), h, patch.dump(),
                           "application/json");
          const double ms = std::chrono::duration<double, std::milli>(Clock::now() - s0).count();
          if (!f || f->status != 200) continue;
          const std::lock_guard lock(mutex);
          scale.push_back(std::stod(f->get_header_value("X-Ivie-Scale")));
          render_ms.push_back(std::stod(f->get_header_value("X-Ivie-Render-Ms")));
          encode_ms.push_back(std::stod(f->get_header_value("X-Ivie-Encode-Ms")));
          motion_ms.push_back(ms);
          if (i == first + frames + 2) last_motion = f->body;
        }
      });
    for (auto& t : flight) t.join();
    fps_sum += (frames + 2) / std::chrono::duration<double>(Clock::now() - t0).count();
    // Release: the still of the last view as the client asks when motion stops, progressively:
    // the first picture (a fast frame when the still is slow), then the refined still.
    const auto s0 = Clock::now();
    const auto since = [&] { return std::chrono::duration<double, std::milli>(Clock::now() - s0).count(); };
    auto still = c.Get(sess + "/frame?motion=0&progressive=1");
    first_ms.push_back(since());
    if (still && still->status == 200 && still->get_header_value("X-Ivie-Refining") == "1")
      still = c.Get(sess + "/frame?motion=0");
    still_ms.push_back(since());
    if (!still || still->status != 200) throw std::runtime_error("still: " + (still ? still->body : std::string("none")));
    if (!last_motion.empty()) {
      const auto bytes = [](const std::string& b) {
        return std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(b.data()), b.size());
      };
      // A frame at its render size compared as the browser shows it: scaled up (bilinear).
      const Image shown = imageio::decode_jpeg(bytes(last_motion)), full = imageio::decode_jpeg(bytes(still->body));
      psnr.push_back(metrics::psnr(shown.width == full.width && shown.height == full.height
                                       ? shown
                                       : pipeline::resize_bilinear(shown, full.width, full.height),
                                   full));
    }
    next += 10;  // the next drag starts from another view (nothing cached)
  }
  c.Delete(sess);
  return {volume,           method,           width,           height,       render_size, budget,
          fps_sum / drags,  median(scale),    median(motion_ms), median(render_ms), median(encode_ms),
          median(psnr),     median(first_ms), median(still_ms),    still_ms.back()};
}

int window_benchmark(int frames) {
  std::optional<LocalServer> server(std::in_place);
  const int port = server->port;
  {
    httplib::Client c("127.0.0.1", port);  // auto's calibration first: it would share the cores
    for (int i = 0; i < 600; ++i) {
      auto h = c.Get("/healthz");
      if (h && json::parse(h->body).value("auto", json::object()).value("state", "") == "ready") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  }
  struct Volume {
    std::string path, name;
    json map;
  };
  const std::vector<Volume> volumes{
      {"embryo.nrrd", "embryo 256^3", {{20, 0, 0, 0, 0}, {80, 0.9, 0.6, 0.4, 0.05}, {197, 1, 1, 1, 0.5}}},
      // The Golgi stack (147 x 137 x 25, 16-bit, values 0..14421): from its 95th percentile (166)
      // up, as bench_methods' sparse map.
      {"xyz_calibrated_16bit__golgi_bfa.tif", "golgi", {{166, 0, 0, 0, 0}, {2000, 1, 0.7, 0.2, 0.3}, {14421, 1, 1, 0.8, 0.8}}}};
  std::vector<WindowRow> rows;
  for (const Volume& v : volumes) {
    if (!std::filesystem::exists(std::filesystem::path(IVIE_SHARED_DATA) / v.path)) continue;
    for (const std::string method : {"auto", "shearwarp", "slices2d"})
      for (const auto& [w, h, budget] : {std::tuple{1280, 800, 16.0}, std::tuple{512, 512, 10.0}})
        for (const bool render_size : {true, false}) {
          WindowRow r = drag_and_release(port, v.path, v.map, method, w, h, budget, frames, render_size);
          r.volume = v.name;
          rows.push_back(r);
          std::fprintf(stderr, "%s %s %dx%d %s done\n", v.name.c_str(), method.c_str(), w, h,
                       render_size ? "render size" : "upscaled");
        }
  }
  server.reset();
  std::printf("ivie-server over HTTP, one session, JPEG q85, motion as the web client sends it (POST .../frame\n"
              "with the camera patch, two in flight), %d frames per drag, 5 drags (medians; fps the mean;\n"
              "last_still: the fifth drag's, after auto's trials)\n"
              "targets (issues 10, 19): 1280x800 16 ms: >= 45 fps at scale >= 0.5, >= 33 dB vs the still, the first\n"
              "picture after release <= 150 ms and the refined still <= 400 ms; 512x512 10 ms: >= 100 fps\n", frames);
  std::printf("# sent: motion frames at their render size (upscale=0, the web client's way; dB_v_still after a\n"
              "# bilinear scale-up, as the browser shows them) or scaled up by the server (upscale=1)\n"
              "# motion_ms: request to answer (two in flight); render_ms, encode_ms: the server's share of it\n"
              "# first_ms: release to the first picture (progressive=1: a fast frame when the still is slow);\n"
              "# still_ms: release to the refined still\n");
  std::printf("%-13s %-10s %9s %-8s %6s %7s %6s %9s %9s %9s %10s %8s %8s %10s\n", "volume", "method", "image", "sent",
              "budget", "fps", "scale", "motion_ms", "render_ms", "encode_ms", "dB_v_still", "first_ms", "still_ms",
              "last_still");
  for (const auto& r : rows)
    std::printf("%-13s %-10s %4dx%-4d %-8s %6.0f %7.1f %6.3f %9.1f %9.1f %9.1f %10.2f %8.1f %8.1f %10.1f\n",
                r.volume.c_str(), r.method.c_str(), r.width, r.height, r.render_size ? "render" : "upscaled", r.budget,
                r.fps, r.scale, r.motion_ms, r.render_ms, r.encode_ms, r.psnr_vs_still, r.first_ms, r.still_ms,
                r.last_still_ms);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--window") return window_benchmark(argc > 2 ? std::atoi(argv[2]) : 40);
  const int frames = argc > 1 ? std::atoi(argv[1]) : 30;
  const json embryo_map = {{20, 0, 0, 0, 0}, {80, 0.9, 0.6, 0.4, 0.05}, {197, 1, 1, 1, 0.5}};
  const json synth_map = {{300, 0, 0, 0, 0}, {1500, 0.3, 0.9, 0.4, 0.05}, {4000, 1, 1, 1, 0.5}};
  const bool have_data = std::filesystem::exists(std::filesystem::path(IVIE_SHARED_DATA) / "embryo.nrrd");

  std::optional<LocalServer> server(std::in_place);
  httplib::Client c("127.0.0.1", server->port);
  c.set_keep_alive(true);
  c.set_read_timeout(120, 0);
  std::vector<Row> rows;
  for (bool motion : {true, false}) {
    if (have_data) rows.push_back(run_session(c, "embryo.nrrd", embryo_map, motion, frames));
    rows.push_back(run_session(c, "demo", synth_map, motion, frames));
  }
  server.reset();
  for (auto& r : rows)
    if (r.volume == "demo") r.volume = "synthetic 256x256x64";

  std::printf("ivie-server, one session over HTTP, 512x512 JPEG q85, slices2d, %d frames (medians, ms)\n", frames);
  std::printf("%-22s %-7s %7s %8s %8s %9s %7s %7s %7s %6s\n", "volume", "mode", "fps", "total", "render",
              "readback", "encode", "http", "slices", "scale");
  for (const auto& r : rows)
    std::printf("%-22s %-7s %7.1f %8.1f %8.1f %9.1f %7.1f %7.1f %7d %6.3f\n", r.volume.c_str(), r.mode.c_str(), r.fps,
                r.total, r.render, r.readback, r.encode, r.http, r.slices, r.scale);
  const double fps1 = two_sessions(1, "demo", synth_map, frames), fps2 = two_sessions(2, "demo", synth_map, frames);
  std::printf("\ntwo sessions in motion on the synthetic volume: --render-threads 1: %.1f frames/s, 2: %.1f frames/s\n",
              fps1, fps2);
  std::printf("\ncsv\nvolume,mode,fps,total_ms,render_ms,readback_ms,encode_ms,http_ms,slices,scale\n");
  for (const auto& r : rows)
    std::printf("%s,%s,%.2f,%.2f,%.2f,%.2f,%.2f,%.2f,%d,%.3f\n", r.volume.c_str(), r.mode.c_str(), r.fps, r.total,
                r.render, r.readback, r.encode, r.http, r.slices, r.scale);
  std::printf("two_sessions,threads1,%.2f\ntwo_sessions,threads2,%.2f\n", fps1, fps2);
  return 0;
}
