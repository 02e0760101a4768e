// Test harness of the server: a real ivie::http::App on a loopback port in this process, a
// real httplib::Client, and stand-ins for the other modules (a volume source over small files,
// a fake renderer whose cost is known, an identity chain) so each claim is checked exactly.
// Depends on: server/http, cpp-httplib, GoogleTest.
#pragma once
#include <gtest/gtest.h>
#include <httplib.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include "renderer/core/errors.h"
#include "renderer/imageio/imageio.h"
#include "server/http/app.h"

namespace ivie::test {

// A tiny uint8 volume: value = (i + j + k) mod 256; made of `dims`.
inline Volume ramp_volume(Dims dims, const std::string& name) {
  Field f = make_field(dims, {1, 1, 1}, SampleType::uint8);
  auto s = f.samples_mut<std::uint8_t>();
  for (std::int64_t k = 0; k < dims[2]; ++k)
    for (std::int64_t j = 0; j < dims[1]; ++j)
      for (std::int64_t i = 0; i < dims[0]; ++i)
        s[static_cast<std::size_t>((k * dims[1] + j) * dims[0] + i)] =
            static_cast<std::uint8_t>((i + j + k) % 256);
  finish_field(f);
  Volume v;
  v.name = name;
  v.channels.push_back(std::make_shared<const Field>(std::move(f)));
  return v;
}

// Files "FAKE nx ny nz" are volumes of that shape; anything else is not a volume.
inline store::VolumeSource fake_source() {
  auto read = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::string magic;
    Dims d{0, 0, 0};
    in >> magic >> d[0] >> d[1] >> d[2];
    if (magic != "FAKE" || d[0] < 1 || d[1] < 1 || d[2] < 1)
      throw file_error(p.string(), "not a fake volume");
    return d;
  };
  store::VolumeSource src;
  src.probe = [read](const std::filesystem::path& p) {
    VolumeInfo info;
    info.dims = read(p);
    info.format = "fake";
    return info;
  };
  src.load = [read](const std::filesystem::path& p, std::size_t, int) {
    return ramp_volume(read(p), p.filename().string());
  };
  src.demo = [] { return ramp_volume({24, 24, 64}, "demo"); };
  return src;
}

// Counts what the fake renderers did, across threads.
struct FakeStats {
  std::atomic<int> renders{0};
  std::atomic<int> running{0}, max_running{0};
};

// Paints the image a grey level of (slices mod 256), and takes `ms_per_slice_mp` ms per slice
// per megapixel (plus 1 ms): a renderer whose cost model is known exactly.
class FakeRenderer : public Renderer {
 public:
  FakeRenderer(FakeStats& stats, double ms_per_slice_mp) : stats_(stats), cost_(ms_per_slice_mp) {}
  RenderResult render(const RenderInput& in, const RenderParams& p) override {
    const int now = ++stats_.running;
    for (int m = stats_.max_running;
         now > m && !stats_.max_running.compare_exchange_weak(m, now);) {
    }
    RenderResult r;
    r.slices = p.slices > 0 ? p.slices : static_cast<int>(in.field->dims[2]);
    const double ms = 1.0 + cost_ * r.slices * p.width * p.height * 1e-6;
    std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(ms));
    r.image = Image(p.width, p.height);
    for (std::size_t i = 0; i < r.image.rgba.size(); ++i)
      r.image.rgba[i] = i % 4 == 3 ? 255 : static_cast<std::uint8_t>(r.slices % 256);
    r.render_ms = ms;
    --stats_.running;
    ++stats_.renders;
    return r;
  }
  std::string method() const override { return "slices2d"; }
  std::string device() const override { return "fake"; }

 private:
  FakeStats& stats_;
  double cost_;
};

class FakeWorkspace : public pool::Workspace {
 public:
  FakeWorkspace(FakeStats& stats, double cost) : renderer_(stats, cost) {}
  Renderer& renderer(const std::string& method) override {
    if (method != "slices2d")
      throw UserError("unsupported", "render.method", "fake: only slices2d");
    return renderer_;
  }
  std::string device() const override { return "fake device"; }

 private:
  FakeRenderer renderer_;
};

// The chain stand-in: the channel itself (tests here send empty chains).
inline pipeline::ChainRunner identity_chain() {
  pipeline::ChainRunner r;
  r.full = [](const Volume& v, int channel, const filters::Chain&, bool) {
    return pipeline::Filtered{
        v.channels.at(static_cast<std::size_t>(channel)), {}, nullptr, 0.0, {}, false};
  };
  return r;
}

// A server on a free loopback port, serving from a thread; stopped and joined on destruction.
class Running {
 public:
  Running(http::Options o, http::Services s)
      : app_(std::make_unique<http::App>(adjust(std::move(o)), std::move(s))) {
    port_ = app_->bind();
    thread_ = std::thread([this] { app_->serve(); });
    // A stop() before the listen loop runs would be lost and the join would wait for ever.
    while (!app_->serving()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ~Running() {
    app_->stop();
    thread_.join();
  }
  int port() const { return port_; }
  http::App& app() { return *app_; }
  httplib::Client client(const std::string& token = "") const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(60, 0);
    if (!token.empty()) c.set_bearer_token_auth(token.c_str());
    return c;
  }

 private:
  static http::Options adjust(http::Options o) {
    o.host = "127.0.0.1";
    o.port = 0;
    o.log_requests = false;
    return o;
  }
  std::unique_ptr<http::App> app_;
  std::thread thread_;
  int port_ = 0;
};

// The JPEG image an answer carries.
inline Image decode_frame(const httplib::Result& r) {
  return imageio::decode_jpeg(
      {reinterpret_cast<const std::uint8_t*>(r->body.data()), r->body.size()});
}

// Services with the fake renderer.
inline http::Services fake_services(FakeStats& stats, double cost = 20.0) {
  return {fake_source(), [&stats, cost] { return std::make_unique<FakeWorkspace>(stats, cost); },
          identity_chain(), nullptr};
}

}  // namespace ivie::test
