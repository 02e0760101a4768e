// A session's data seen besides its frame, as routes: the histogram and boundary histogram of
// the chain's output, and slice views. Depends on: cpp-httplib, server/pipeline, http/answers.
#include <httplib.h>

#include "server/http/answers.h"
#include "server/http/app.h"
#include "server/http/detail.h"

namespace ivie::http {

using namespace detail;
using nlohmann::json;

void App::routes_explore(const AddRoute& add) {
  add("GET", std::string(kSessionPath) + "/histogram", [this](Req req, Res res) {
    const Query q = query(req, {"bins", "channel"});
    const int bins = int_param(q, "bins", 256, 1, 65536);
    const auto snap = sessions_.get(req.matches[1], owner());
    // ?channel=N: entry N of the scene's `channels` (its own chain's output).
    const auto f = frames_.filtered(snap, int_param(q, "channel", 0, 0, 1023));
    // The range and counts of what the colour map sees: point stages (window / level, ...)
    // are folded into the classification, not applied to the field.
    const auto [lo, hi] = pipeline::mapped_range(*f.field, f.point_map);
    json stage_ms = json::array();
    for (const auto& t : f.stage_ms) stage_ms.push_back(t ? json(*t) : json(nullptr));
    send_json(res, {{"bins", bins},
                    {"lo", lo},
                    {"hi", hi},
                    {"range", {lo, hi}},
                    {"counts", frames_.histogram(*f.field, bins, f.point_map)},
                    // Float samples outside every bin (lo and hi are the finite range).
                    {"nonfinite",
                     {{"nan", f.field->nonfinite.nan},
                      {"pos_inf", f.field->nonfinite.pos_inf},
                      {"neg_inf", f.field->nonfinite.neg_inf}}},
                    {"stage_ms", stage_ms},
                    {"chain_ms", f.ms},
                    {"version", snap.version}});
  });
  add("GET", std::string(kSessionPath) + "/boundary-histogram", [this](Req req, Res res) {
    const Query q =
        query(req, {"threshold", "percentile", "bins", "smoothing", "sigma", "presmooth",
                    "min_prominence", "relative", "thin", "scales", "channel"});
    const auto [options, sigmas] = boundary_query(q);
    const auto snap = sessions_.get(req.matches[1], owner());
    const auto f = frames_.filtered(snap, int_param(q, "channel", 0, 0, 1023));
    json j = frames_.boundary_histogram(*f.field, options, sigmas);
    j["version"] = snap.version;
    send_json(res, j);
  });
  add("GET", std::string(kSessionPath) + "/slice", [this](Req req, Res res) {
    const Query q = query(req, {"axis", "index", "format", "width", "height"});
    const auto axis = q.find("axis");
    if (axis == q.end() || (axis->second != "x" && axis->second != "y" && axis->second != "z"))
      throw bad_query("axis", "must be x, y or z");
    if (!q.count("index")) throw bad_query("index", "is required (a voxel plane number)");
    const int index = int_param(q, "index", 0, 0, 1 << 30);
    const auto format = q.count("format") ? q.at("format") : "png";
    if (format != "png" && format != "jpeg") throw bad_query("format", "must be png or jpeg");
    const auto snap = sessions_.get(req.matches[1], owner());
    const auto slice =
        frames_.slice(snap, axis->second[0] - 'x', index, int_param(q, "width", 0, 1, 4096),
                      int_param(q, "height", 0, 1, 4096),
                      format == "png" ? protocol::ImageFormat::png : protocol::ImageFormat::jpeg);
    res.set_header("X-Ivie-Scene-Version", std::to_string(snap.version));
    res.set_content(reinterpret_cast<const char*>(slice.bytes.data()), slice.bytes.size(),
                    slice.content_type.c_str());
  });
}

}  // namespace ivie::http
