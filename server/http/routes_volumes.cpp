// The volumes as routes: the list of what the data root holds, and uploads (streamed to disk,
// checked by loading, deleted). Depends on: cpp-httplib, server/{store,upload}, protocol/display.
#include <httplib.h>

#include <memory>

#include "protocol/display/defaults.h"
#include "server/http/answers.h"
#include "server/http/app.h"
#include "server/http/detail.h"
#include "server/upload/upload.h"

namespace ivie::http {

using namespace detail;
using nlohmann::json;

namespace {

json volume_json(const VolumeInfo& v) {
  json levels = json::array();
  for (const LevelInfo& l : v.levels_or_one())
    levels.push_back({{"dims", l.dims}, {"spacing", l.spacing}});
  return {{"name", v.name},
          {"dims", v.dims},
          {"spacing", v.spacing},
          {"type", to_string(v.type)},
          {"channels", v.channels},
          {"unit", v.unit},
          {"format", v.format},
          {"file_type", v.file_type},
          {"notes", v.notes},
          {"bytes", v.bytes()},
          {"times", v.times},
          {"levels", levels},
          {"channel_colors", display::channel_colors(v.channel_colors, v.channels)}};
}

}  // namespace

void App::routes_volumes(const AddRoute& add) {
  httplib::Server& svr = *http_;
  add("GET", "/api/v1/volumes", [this](Req req, Res res) {
    query(req, {});
    json list = json::array();
    for (const auto& v : store_.list()) list.push_back(volume_json(v));
    send_json(res, {{"volumes", list}});
  });

  // Uploads stream to disk (a content-reader route, dispatched before the table's) and are
  // checked by loading them like any other volume.
  auto uploads = std::make_shared<upload::Uploads>(
      options_.data_root, options_.upload_quota,
      [this](const std::string& name) {
        store_.acquire(name);
        VolumeInfo info = services_.volumes.probe(store_.resolve(name));
        info.name = name;
        return volume_json(info);
      },
      options_.upload_quota_per_token);
  add("DELETE", kUploadPath, [this, uploads](Req req, Res res) {
    query(req, {});
    // The file goes first: forgetting first would let an acquire in between load it again and
    // keep that copy after the file is gone.
    store_.forget(uploads->remove(req.matches[1]));
    res.status = 204;
  });
  svr.Post("/api/v1/volumes", [uploads](Req req, Res res, const httplib::ContentReader& body) {
    uploads->handle(req, res, body, *owner());
  });
}

}  // namespace ivie::http
