// The server's own state as routes: /healthz, /metrics (with the memory budget's parts) and
// /api/v1/openapi.yaml. Depends on: cpp-httplib, server/{memory,apidoc}, renderer/filters.
#include <httplib.h>

#include "protocol/scene.h"
#include "renderer/filters/scratch.h"
#include "server/apidoc/apidoc.h"
#include "server/http/answers.h"
#include "server/http/app.h"
#include "server/http/detail.h"
#include "server/memory/memory.h"

namespace ivie::http {

using namespace detail;
using nlohmann::json;

namespace {

// malloc's own figures: where resident memory that no part accounts for may sit.
json allocator_json(const memory::ProcessMemory& m) {
  return {{"in_use", m.in_use}, {"free", m.free}, {"heap", m.heap}, {"mapped", m.mapped}};
}

}  // namespace

void App::routes_service(const AddRoute& add) {
  add("GET", "/healthz", [this](Req, Res res) {
    const memory::ProcessMemory process = memory::process_memory();
    json health = {{"status", "ok"},
                   {"instance", options_.instance_id},
                   {"gl_renderer", pool_.device()},
                   {"render_threads", pool_.threads()},
                   {"methods", protocol::known_methods()},
                   {"sessions", sessions_.size()},
                   {"memory",
                    {{"budget", options_.memory_budget},
                     {"process_resident", process.resident},
                     {"allocator", allocator_json(process)},
                     {"parts", memory_parts()}}}};
    if (services_.calibration) health["auto"] = services_.calibration->status();
    send_json(res, health);
  });
  add("GET", "/metrics",
      [this](Req, Res res) { res.set_content(metrics_text(), "text/plain; version=0.0.4"); });
  add("GET", "/api/v1/openapi.yaml", [](Req req, Res res) {
    query(req, {});
    res.set_content(std::string(apidoc::openapi_yaml()), "application/yaml");
  });
}

std::string App::metrics_text() {
  const auto cache = frames_.cache().bytes();
  const auto pool = pool_.stats();
  metrics_.set("ivie_frame_cache_hits_total", {}, static_cast<double>(frames_.cache().hits()));
  metrics_.set("ivie_frame_cache_misses_total", {}, static_cast<double>(frames_.cache().misses()));
  metrics_.set("ivie_frames_superseded_total", {}, static_cast<double>(pool.superseded));
  metrics_.set("ivie_sessions", {}, static_cast<double>(sessions_.size()));
  metrics_.set("ivie_volumes_loaded", {}, static_cast<double>(store_.resident_count()));
  metrics_.set("ivie_volume_bytes", {}, static_cast<double>(store_.resident_bytes()));
  metrics_.set("ivie_memory_budget_bytes", {}, static_cast<double>(store_.memory_budget()));
  metrics_.set("ivie_frame_cache_bytes", {}, static_cast<double>(cache));
  metrics_.set("ivie_render_queue", {}, static_cast<double>(pool.queued));
  metrics_.set("ivie_render_busy", {}, static_cast<double>(pool.busy));
  const memory::ProcessMemory process = memory::process_memory();
  metrics_.set("ivie_process_resident_bytes", {}, static_cast<double>(process.resident));
  const json allocator = allocator_json(process);
  for (const auto& [kind, bytes] : allocator.items())
    metrics_.set("ivie_allocator_bytes", {{"kind", kind}}, bytes.get<double>());
  const json parts = memory_parts();
  for (const auto& [part, bytes] : parts.items()) {
    metrics_.set("ivie_memory_bytes", {{"part", part}}, bytes["bytes"].get<double>());
    if (bytes.contains("budget"))
      metrics_.set("ivie_memory_part_budget_bytes", {{"part", part}},
                   bytes["budget"].get<double>());
  }
  return metrics_.text();
}

json App::memory_parts() {
  const MemoryPlan plan = plan_memory(options_);
  const auto part = [](std::size_t bytes, std::size_t budget) {
    return json{{"bytes", bytes}, {"budget", budget}};
  };
  return {{"volumes", part(store_.resident_bytes() + store_.loading_bytes(), plan.volumes)},
          {"chain", part(frames_.chain_bytes(), plan.chain)},
          {"scratch", part(filters::pooled_bytes(), plan.scratch)},
          {"gl", part(pool_.stats().resident_bytes, plan.gl)},
          {"frames", part(frames_.cache().bytes(), plan.frames)},
          {"sessions", {{"bytes", sessions_.bytes()}}}};
}

}  // namespace ivie::http
