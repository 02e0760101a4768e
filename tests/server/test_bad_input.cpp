// The bad-input corpus of issue 9: several hundred hostile or mistaken requests against a real
// server on loopback, each with the answer it must get (a 4xx JSON error naming the field; never
// a 500 for a client's mistake, never a crash) and a /healthz check after it; raw-socket cases
// for what a client library cannot send; slow and bursting clients.
// Depends on: server/http (tests/server/harness.h), the volume loaders, the filters evaluator,
// tests/server/raw_http.h, GoogleTest, nlohmann-json.
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "harness.h"
#include "raw_http.h"
#include "renderer/filters/evaluator.h"

using namespace ivie;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------------------------------------
// Cases that fail on the current server. Each is run; a mismatch is reported as a skip (with
// what it got) so CI stays green while issue 9 is worked on, and a pass prints a reminder to
// remove it here. IVIE_BAD_INPUT_STRICT=1 turns them into failures. /tmp/h7_failures.txt lists
// them with what they get.
// None now: the last four (a NUL query name's empty message, a TLS handshake and a header line
// without a colon left to the library, pipelined requests dropped) are fixed (server/net frames
// and checks request heads; UserError keeps a message past a NUL).
const std::set<std::string> kKnownFailures = {};
// Cases that kill the server process today (so the test process too): not run unless strict.
const std::set<std::string> kKnownCrashes = {};
// ---------------------------------------------------------------------------------------------

bool strict() {
  const char* s = std::getenv("IVIE_BAD_INPUT_STRICT");
  return s && std::string(s) == "1";
}

// What an answer must be. `field` "*" means any non-empty field; `codes` empty means a success
// answer (only the status is checked).
struct Expect {
  std::set<int> statuses;
  std::set<std::string> codes;
  std::string field;
};

Expect error(int status, std::string code, std::string field) {
  return {{status}, {std::move(code)}, std::move(field)};
}
Expect invalid(std::string field) { return error(400, "invalid_field", std::move(field)); }
// A number JSON cannot hold as a double (1e999): the parser itself refuses it, so either code
// is right, but the field must still be named (issue 9, "What was seen" 3).
Expect overflow(std::string field) {
  return {{400}, {"invalid_field", "bad_json"}, std::move(field)};
}
Expect success(int status) { return {{status}, {}, ""}; }

enum class Server { plain, token, full };

struct Case {
  std::string name;     // unique, [A-Za-z0-9_]
  std::string route;    // for reports: "PATCH /api/v1/sessions/{id}"
  std::string request;  // the raw request; "{id}" stands for the fixture's session
  Expect expect;
  Server server = Server::plain;
  bool session_unchanged = false;  // a refused PATCH: the session is still at version 1 and renders
};

std::string describe(const Expect& e) {
  std::string s;
  for (const int st : e.statuses) s += (s.empty() ? "" : "|") + std::to_string(st);
  std::string c;
  for (const auto& code : e.codes) c += (c.empty() ? "" : "|") + code;
  if (!c.empty()) s += " " + c + " field=" + e.field;
  return s;
}

// ---- the corpus --------------------------------------------------------------------------------

constexpr const char* kToken = "s3cret";
constexpr std::size_t kMaxBody = 64 * 1024;  // --max-body of the test server
// The fixture's session: fine.nrrd (spacing 0.16, so a physical sigma of 10 is 62.5 voxels).
const char* kSessionScene = R"({"volume":{"path":"fine.nrrd"},"image":{"width":64,"height":64}})";

class Corpus {
 public:
  std::vector<Case> cases;

  void add(std::string name, std::string route, std::string request, Expect e,
           Server server = Server::plain, bool unchanged = false) {
    for (char& ch : name)
      if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
    if (!names_.insert(name).second) {
      std::fprintf(stderr, "test_bad_input: duplicate case %s\n", name.c_str());
      std::abort();
    }
    cases.push_back(
        {std::move(name), std::move(route), std::move(request), std::move(e), server, unchanged});
  }

  // A scene body sent to a route that takes one.
  struct BodyRoute {
    const char* tag;
    const char* method;
    const char* target;
  };
  static constexpr BodyRoute kCreate{"create", "POST", "/api/v1/sessions"};
  static constexpr BodyRoute kPatch{"patch", "PATCH", "/api/v1/sessions/{id}"};
  static constexpr BodyRoute kRender{"render", "POST", "/api/v1/render"};
  // A patch and a frame in one round trip (an empty body is just a frame).
  static constexpr BodyRoute kPatchFrame{"patchframe", "POST", "/api/v1/sessions/{id}/frame"};

  void body(const BodyRoute& r, const std::string& name, const std::string& body, Expect e) {
    const bool patch = std::string(r.tag).rfind("patch", 0) == 0;
    add(std::string(r.tag) + "_" + name, std::string(r.method) + " " + r.target,
        test::http_request(r.method, r.target, body), std::move(e), Server::plain, patch);
  }
  void body_all(const std::string& name, const std::string& b, const Expect& e) {
    for (const auto& r : {kCreate, kPatch, kRender}) body(r, name, b, e);
    if (!b.empty()) body(kPatchFrame, name, b, e);
  }
  void get(const std::string& name, const std::string& target, Expect e) {
    add(name, "GET " + target.substr(0, target.find('?')), test::http_request("GET", target),
        std::move(e));
  }

 private:
  std::set<std::string> names_;
};

// A numeric scene field: `tmpl` is the body with "@" where the value goes.
struct NumberField {
  std::string field;
  std::string tmpl;
  double lo, hi;
  bool integer = false;
  bool open_lo = false;
  bool session_only = false;  // the "session" key: not part of a stateless render
};

std::string replace_at(const std::string& tmpl, const std::string& value) {
  std::string s = tmpl;
  s.replace(s.find('@'), 1, value);
  return s;
}

std::string number_text(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

const std::vector<NumberField>& number_fields() {
  const std::string explicit_cam = R"("eye":[0,0,100],"center":[0,0,0],"up":[0,1,0])";
  const auto stage = [](const std::string& op_and_params) {
    return R"({"transfer":{"chain":[{"op":)" + op_and_params + "}]}}";
  };
  static const std::vector<NumberField> f = {
      {"camera.azimuth_deg", R"({"camera":{"azimuth_deg":@}})", -1e6, 1e6},
      {"camera.elevation_deg", R"({"camera":{"elevation_deg":@}})", -90, 90},
      {"camera.zoom", R"({"camera":{"zoom":@}})", 1e-3, 1e4, false, true},
      {"camera.fov_y_deg", R"({"camera":{)" + explicit_cam + R"(,"fov_y_deg":@}})", 0, 179, false,
       true},
      {"camera.parallel_scale",
       R"({"camera":{)" + explicit_cam + R"(,"projection":"orthographic","parallel_scale":@}})", 0,
       1e30, false, true},
      {"camera.eye[0]", R"({"camera":{"eye":[@,0,100],"center":[0,0,0],"up":[0,1,0]}})", -1e30,
       1e30},
      {"camera.center[1]", R"({"camera":{"eye":[0,0,100],"center":[0,@,0],"up":[0,1,0]}})", -1e30,
       1e30},
      {"camera.up[2]", R"({"camera":{"eye":[0,0,100],"center":[0,0,0],"up":[0,1,@]}})", -1e30,
       1e30},
      {"volume.channel", R"({"volume":{"path":"fine.nrrd","channel":@}})", 0, 0, true},
      {"render.slices", R"({"render":{"slices":@}})", 0, 16384, true},
      {"render.step", R"({"render":{"step":@}})", 0, 64},
      {"render.background[0]", R"({"render":{"background":[@,0,0]}})", 0, 1},
      {"render.iso.values[0]", R"({"render":{"iso":{"values":[@]}}})", -1e30, 1e30},
      {"render.iso.width", R"({"render":{"iso":{"width":@}}})", 0, 1e30},
      {"render.boundary.threshold", R"({"render":{"boundary":{"threshold":@}}})", 0, 1e30},
      {"render.boundary.scale", R"({"render":{"boundary":{"scale":@}}})", 0, 1e30},
      {"image.width", R"({"image":{"width":@}})", 1, 4096, true},
      {"image.height", R"({"image":{"height":@}})", 1, 4096, true},
      {"image.quality", R"({"image":{"quality":@}})", 1, 100, true},
      {"session.motion_budget_ms", R"({"session":{"motion_budget_ms":@}})", 1, 10000, false, false,
       true},
      {"transfer.colormap[0][0]", R"({"transfer":{"colormap":[[@,0,0,0,0],[255,1,1,1,1]]}})", -1e30,
       1e30},
      {"transfer.colormap[0][1]", R"({"transfer":{"colormap":[[0,@,0,0,0],[255,1,1,1,1]]}})", 0, 1},
      {"transfer.colormap[1][4]", R"({"transfer":{"colormap":[[0,0,0,0,0],[255,1,1,1,@]]}})", 0, 1},
      {"transfer.chain[0].sigma", stage(R"("gaussian","sigma":@)"), 0, 32},
      {"transfer.chain[0].sigma[1]", stage(R"("gaussian","sigma":[1,@,1])"), 0, 32},
      {"transfer.chain[0].center", stage(R"("window","width":10,"center":@)"), -1e30, 1e30},
      {"transfer.chain[0].width", stage(R"("window","center":10,"width":@)"), 0, 1e30, false, true},
      {"transfer.chain[0].gamma", stage(R"("gamma","gamma":@)"), 0, 100, false, true},
      {"transfer.chain[0].bins", stage(R"("equalize","bins":@)"), 2, 65536, true},
      {"transfer.chain[0].size", stage(R"("mean","size":@)"), 1, 15, true},
      {"transfer.chain[0].threshold", stage(R"("gradient_threshold","threshold":@)"), 0, 1e30},
      {"transfer.chain[0].kappa", stage(R"("diffusion","iterations":1,"step":0.1,"kappa":@)"), 0,
       1e30, false, true},
      {"transfer.chain[0].iterations", stage(R"("diffusion","kappa":1,"step":0.1,"iterations":@)"),
       1, 200, true},
      {"transfer.chain[0].step", stage(R"("diffusion","kappa":1,"iterations":1,"step":@)"), 0,
       1.0 / 6.0, false, true},
      {"transfer.chain[0].points[0][0]", stage(R"("intensity_table","points":[[@,0],[1e29,1]])"),
       -1e30, 1e30},
      {"transfer.chain[0].sigma__unsharp", stage(R"("unsharp","gamma":1,"sigma":@)"), 0, 32},
  };
  return f;
}

// The field a NumberField's errors name (the unsharp twin reuses "sigma").
std::string field_of(const NumberField& f) { return f.field.substr(0, f.field.find("__")); }

void add_number_cases(Corpus& c) {
  for (const auto& f : number_fields()) {
    const std::string field = field_of(f);
    const std::string name = f.field;
    std::vector<std::pair<std::string, std::string>> bad = {
        {"string", "\"1\""}, {"bool", "true"}, {"null", "null"}, {"object", "{}"}};
    if (f.integer) bad.push_back({"fraction", number_text(f.lo + 0.5)});
    if (f.lo > -1e29) bad.push_back({"below", number_text(f.open_lo ? f.lo : f.lo - 1)});
    if (f.hi < 1e29) bad.push_back({"above", number_text(f.hi + 1)});
    for (const auto& [kind, value] : bad) {
      c.body(Corpus::kCreate, name + "_" + kind, replace_at(f.tmpl, value), invalid(field));
    }
    // 1e999 and -1e999 are not doubles: on every route that takes a body.
    for (const auto& [kind, value] :
         {std::pair{"1e999", "1e999"}, std::pair{"minus1e999", "-1e999"}}) {
      for (const auto& r :
           {Corpus::kCreate, Corpus::kPatch, Corpus::kRender, Corpus::kPatchFrame}) {
        if (f.session_only && std::string(r.tag) == "render") continue;
        c.body(r, name + "_" + kind, replace_at(f.tmpl, value), overflow(field));
      }
    }
    // A wrong type on the two other routes too (the merge path of PATCH, the stateless render).
    c.body(Corpus::kPatch, name + "_string", replace_at(f.tmpl, "\"1\""), invalid(field));
    if (!f.session_only)
      c.body(Corpus::kRender, name + "_string", replace_at(f.tmpl, "\"1\""), invalid(field));
  }
  c.body(Corpus::kRender, "session_key", R"({"session":{"motion_budget_ms":10}})",
         invalid("session"));
}

void add_body_syntax_cases(Corpus& c) {
  const std::vector<std::pair<std::string, std::string>> not_json = {
      {"unterminated", "{not json"},
      {"trailing_comma", R"({"camera":{"zoom":1},})"},
      {"nan_literal", R"({"camera":{"zoom":NaN}})"},
      {"infinity_literal", R"({"camera":{"zoom":Infinity}})"},
      {"single_quotes", "{'camera':{}}"},
      {"raw_ff_fe", "\xff\xfe{}"},
      {"lone_surrogate_escape", R"({"volume":{"path":"\ud800.nrrd"}})"},
      {"deep_open_arrays", std::string(20000, '[')},
      {"two_documents", "{}{}"},
      {"nul_byte", std::string("{\"camera\"\0:{}}", 14)},
  };
  for (const auto& [name, b] : not_json)
    c.body_all("json_" + name, b, error(400, "bad_json", "body"));
  for (const auto& [name, b] :
       std::vector<std::pair<std::string, std::string>>{{"array", "[1,2]"},
                                                        {"null", "null"},
                                                        {"number", "42"},
                                                        {"string", "\"scene\""},
                                                        {"empty", ""}})
    c.body_all("json_not_object_" + name, b, error(400, "bad_json", "body"));
  c.body_all("json_not_object_top_1e999", "1e999", overflow("body"));
  // Deep but valid JSON under an unknown key: the key is named, the depth does no harm.
  c.body_all("json_deep_unknown_key",
             R"({"deep":)" + std::string(10000, '[') + std::string(10000, ']') + "}",
             invalid("deep"));

  // Invalid UTF-8 inside JSON strings ("What was seen" 1): refused, never a crash; the parser
  // may refuse the body or the field (both are named).
  const Expect utf8 = {{400}, {"bad_json", "invalid_field"}, "*"};
  for (const auto& [name, bytes] :
       std::vector<std::pair<std::string, std::string>>{{"ff_fe", "\xff\xfe"},
                                                        {"c3_28", "\xc3\x28"},
                                                        {"overlong_slash", "\xc0\xaf"},
                                                        {"surrogate", "\xed\xa0\x80"},
                                                        {"truncated", "\xe2\x82"}}) {
    c.body_all("utf8_volume_path_" + name, R"({"volume":{"path":")" + bytes + R"(.nrrd"}})", utf8);
    c.body_all("utf8_chain_op_" + name, R"({"transfer":{"chain":[{"op":")" + bytes + R"("}]}})",
               utf8);
    c.body(Corpus::kCreate, "utf8_key_" + name, "{\"" + bytes + "\":1}", utf8);
    c.body(Corpus::kCreate, "utf8_method_" + name, R"({"render":{"method":")" + bytes + R"("}})",
           utf8);
  }
}

void add_field_cases(Corpus& c) {
  // Unknown keys at every level name themselves.
  for (const auto& [body, field] : std::vector<std::pair<std::string, std::string>>{
           {R"({"colour":1})", "colour"},
           {R"({"volume":{"path":"fine.nrrd","x":1}})", "volume.x"},
           {R"({"camera":{"x":1}})", "camera.x"},
           {R"({"transfer":{"x":1}})", "transfer.x"},
           {R"({"render":{"x":1}})", "render.x"},
           {R"({"render":{"iso":{"x":1}}})", "render.iso.x"},
           {R"({"render":{"boundary":{"x":1}}})", "render.boundary.x"},
           {R"({"image":{"x":1}})", "image.x"},
           {R"({"transfer":{"chain":[{"op":"laplacian","x":1}]}})", "transfer.chain[0].x"},
           {R"({"transfer":{"chain":[{"op":"gaussian","sigma":1,"size":3}]}})",
            "transfer.chain[0].size"}})
    c.body_all("unknown_key_" + field, body, invalid(field));
  c.body(Corpus::kCreate, "unknown_key_session.x", R"({"session":{"x":1}})", invalid("session.x"));
  c.body(Corpus::kPatch, "unknown_key_session.x", R"({"session":{"x":1}})", invalid("session.x"));

  // Sections of the wrong type.
  for (const auto& [key, value] :
       std::vector<std::pair<std::string, std::string>>{{"volume", "\"fine.nrrd\""},
                                                        {"camera", "5"},
                                                        {"transfer", "true"},
                                                        {"render", "[]"},
                                                        {"image", "null"}})
    c.body_all("section_type_" + key, "{\"" + key + "\":" + value + "}", invalid(key));
  c.body(Corpus::kCreate, "section_type_session", R"({"session":1})", invalid("session"));

  // Enumerations and strings.
  for (const auto& [name, body, field] :
       std::vector<std::tuple<std::string, std::string, std::string>>{
           {"projection_fisheye", R"({"camera":{"projection":"fisheye"}})", "camera.projection"},
           {"projection_number", R"({"camera":{"projection":5}})", "camera.projection"},
           {"method_magic", R"({"render":{"method":"magic"}})", "render.method"},
           {"method_number", R"({"render":{"method":3}})", "render.method"},
           {"mode_xray", R"({"render":{"mode":"xray"}})", "render.mode"},
           {"format_gif", R"({"image":{"format":"gif"}})", "image.format"},
           {"subsampling_411", R"({"image":{"subsampling":"411"}})", "image.subsampling"},
           {"subsampling_number", R"({"image":{"subsampling":444}})", "image.subsampling"},
           {"background_two", R"({"render":{"background":[0,0]}})", "render.background"},
           {"iso_values_object", R"({"render":{"iso":{"values":{}}}})", "render.iso.values"},
           {"iso_values_65",
            R"({"render":{"iso":{"values":[)" +
                [] {
                  std::string s;
                  for (int i = 0; i < 65; ++i) s += (i ? "," : "") + std::to_string(i);
                  return s;
                }() +
                "]}}}",
            "render.iso.values"},
           {"camera_both_kinds",
            R"({"camera":{"zoom":2,"eye":[0,0,1],"center":[0,0,0],"up":[0,1,0]}})", "camera"},
           {"camera_explicit_no_up", R"({"camera":{"eye":[0,0,1],"center":[0,0,0]}})", "camera"},
           {"camera_eye_is_center", R"({"camera":{"eye":[1,1,1],"center":[1,1,1],"up":[0,1,0]}})",
            "camera.center"},
           {"camera_up_parallel", R"({"camera":{"eye":[0,0,5],"center":[0,0,0],"up":[0,0,1]}})",
            "camera.up"},
           {"camera_eye_short", R"({"camera":{"eye":[0,0],"center":[0,0,0],"up":[0,1,0]}})",
            "camera.eye"},
           {"colormap_not_array", R"({"transfer":{"colormap":5}})", "transfer.colormap"},
           {"colormap_empty", R"({"transfer":{"colormap":[]}})", "transfer.colormap"},
           {"colormap_point_4", R"({"transfer":{"colormap":[[0,0,0,0]]}})", "transfer.colormap[0]"},
           {"colormap_decreasing", R"({"transfer":{"colormap":[[10,0,0,0,0],[5,1,1,1,1]]}})",
            "transfer.colormap[1][0]"},
           {"chain_not_array", R"({"transfer":{"chain":{}}})", "transfer.chain"},
           {"chain_stage_number", R"({"transfer":{"chain":[1]}})", "transfer.chain[0]"},
           {"chain_no_op", R"({"transfer":{"chain":[{}]}})", "transfer.chain[0].op"},
           {"chain_op_number", R"({"transfer":{"chain":[{"op":7}]}})", "transfer.chain[0].op"},
           {"chain_op_unknown", R"({"transfer":{"chain":[{"op":"nope"}]}})",
            "transfer.chain[0].op"},
           {"chain_enabled_string",
            R"({"transfer":{"chain":[{"op":"laplacian","enabled":"yes"}]}})",
            "transfer.chain[0].enabled"},
           {"chain_units_furlongs",
            R"({"transfer":{"chain":[{"op":"gaussian","sigma":1,"units":"furlongs"}]}})",
            "transfer.chain[0].units"},
           {"chain_sigma_all_zero", R"({"transfer":{"chain":[{"op":"gaussian","sigma":[0,0,0]}]}})",
            "transfer.chain[0].sigma"},
           {"chain_sigma_missing", R"({"transfer":{"chain":[{"op":"gaussian"}]}})",
            "transfer.chain[0].sigma"},
           {"chain_size_even", R"({"transfer":{"chain":[{"op":"median","size":4}]}})",
            "transfer.chain[0].size"},
           {"chain_mask_short",
            R"({"transfer":{"chain":[{"op":"convolve","size":3,"mask":[1,2]}]}})",
            "transfer.chain[0].mask"},
           {"chain_points_not_increasing",
            R"({"transfer":{"chain":[{"op":"intensity_table","points":[[5,0],[5,1]]}]}})",
            "transfer.chain[0].points[1][0]"},
           {"chain_second_stage_bad",
            R"({"transfer":{"chain":[{"op":"laplacian"},{"op":"erode","size":0}]}})",
            "transfer.chain[1].size"},
           {"chain_65_stages",
            R"({"transfer":{"chain":[)" +
                [] {
                  std::string s;
                  for (int i = 0; i < 65; ++i)
                    s += std::string(i ? "," : "") + R"({"op":"laplacian"})";
                  return s;
                }() +
                "]}}",
            "transfer.chain"},
           {"image_width_huge", R"({"image":{"width":1000000000}})", "image.width"},
           {"render_slices_huge", R"({"render":{"slices":1000000000}})", "render.slices"},
           {"channel_absent", R"({"volume":{"path":"fine.nrrd","channel":1}})", "volume.channel"},
       })
    c.body_all(name, body, invalid(field));

  // A Gaussian in physical units whose sigma is 62.5 voxels on fine.nrrd (spacing 0.16): refused
  // where it is set, not at every later frame ("What was seen" 9).
  const std::string physical =
      R"({"volume":{"path":"fine.nrrd"},"transfer":{"chain":[{"op":"gaussian","sigma":10,"units":"physical"}]}})";
  c.body_all("physical_sigma_62_voxels", physical, invalid("transfer.chain[0].sigma"));
  c.body_all(
      "physical_unsharp_sigma_62_voxels",
      R"({"volume":{"path":"fine.nrrd"},"transfer":{"chain":[{"op":"unsharp","gamma":1,"sigma":[1,10,1],"units":"physical"}]}})",
      invalid("transfer.chain[0].sigma"));
  // ... and the same sigma in voxels within range is fine (a positive control).
  c.body(Corpus::kPatch, "physical_sigma_in_range",
         R"({"transfer":{"chain":[{"op":"gaussian","sigma":2,"units":"physical"}]}})",
         success(200));
}

void add_volume_path_cases(Corpus& c, const fs::path& outside) {
  const Expect forbidden = error(403, "forbidden", "volume.path");
  const Expect missing = error(404, "not_found", "volume.path");
  const Expect bad_file = error(400, "bad_file", "volume.path");
  // A name longer than the file system takes: any 4xx naming volume.path (it cannot resolve).
  const Expect kTooLong = {
      {400, 403, 404}, {"invalid_field", "not_found", "bad_file", "forbidden"}, "volume.path"};
  const auto path_body = [](const std::string& p) {
    return json{{"volume", {{"path", p}}}}.dump();
  };
  for (const auto& [name, p, e] : std::vector<std::tuple<std::string, std::string, Expect>>{
           {"dotdot", "../outside.nrrd", forbidden},
           {"sub_dotdot_dotdot", "sub/../../outside.nrrd", forbidden},
           {"absolute", outside.string(), forbidden},
           {"etc_passwd", "/etc/passwd", forbidden},
           {"dev_zero", "/dev/zero", forbidden},
           {"symlink_out", "link-out.nrrd", forbidden},
           {"many_dotdots", "a/b/../../../../../../../../etc/passwd", forbidden},
           {"missing", "missing.nrrd", missing},
           {"percent_dotdot_literal", "%2e%2e/outside.nrrd", missing},
           {"not_a_volume", "README", bad_file},
           // A folder is not a volume file: "not readable" or "no such volume" both say so.
           {"folder", "sub", {{400, 404}, {"bad_file", "not_found"}, "volume.path"}},
           {"dot", ".", {{400, 404}, {"bad_file", "not_found"}, "volume.path"}},
           {"nrrd_magic_then_random", "bomb.nrrd", bad_file},
           {"nrrd_header_only", "header-only.nrrd", bad_file},
           // An upload reads only itself (issue 23): a detached header already in uploads/ (put
           // there before uploads were refused it) opens nothing; one of the operator's may.
           {"upload_detached", "uploads/peek.nhdr", forbidden},
           {"detached_truncated_data", "sub/truncated.nhdr", bad_file},
           {"empty", "", invalid("volume.path")},
           {"newline", "fine.nrrd\nx", missing},
           {"long_component", std::string(300, 'a') + ".nrrd", kTooLong},
           {"long_path",
            [] {
              std::string s;
              for (int i = 0; i < 1000; ++i) s += "abcdefgh/";
              return s + "x.nrrd";
            }(),
            kTooLong},
       })
    for (const auto& r : {Corpus::kCreate, Corpus::kPatch, Corpus::kRender})
      c.body(r, "volume_path_" + name, path_body(p), e);
  // An embedded NUL must not be cut off and the rest accepted ("What was seen" 9).
  for (const auto& r : {Corpus::kCreate, Corpus::kPatch, Corpus::kRender}) {
    c.body(r, "volume_path_embedded_nul", R"({"volume":{"path":"fine.nrrd\u0000.png"}})",
           invalid("volume.path"));
    c.body(r, "volume_path_number", R"({"volume":{"path":5}})", invalid("volume.path"));
  }
  // Positive controls: the same routes accept a good volume.
  c.body(Corpus::kCreate, "ok_create", R"({"volume":{"path":"sub/b.nrrd"}})", success(201));
  c.body(Corpus::kCreate, "ok_create_detached", R"({"volume":{"path":"sub/detached.nhdr"}})",
         success(201));
  c.body(Corpus::kCreate, "ok_create_dotdot_inside", R"({"volume":{"path":"sub/../fine.nrrd"}})",
         success(201));
  c.body(Corpus::kRender, "ok_render",
         R"({"volume":{"path":"fine.nrrd"},"image":{"width":32,"height":32}})", success(200));
}

void add_query_cases(Corpus& c) {
  const std::string frame = "/api/v1/sessions/{id}/frame";
  for (const auto& [q, field] :
       std::vector<std::pair<std::string, std::string>>{{"motion=2", "motion"},
                                                        {"motion=yes", "motion"},
                                                        {"motion=", "motion"},
                                                        {"motion=1e999", "motion"},
                                                        {"motion=-1e999", "motion"},
                                                        {"quality=0", "quality"},
                                                        {"quality=101", "quality"},
                                                        {"quality=50.5", "quality"},
                                                        {"quality=1e999", "quality"},
                                                        {"quality=-1e999", "quality"},
                                                        {"quality=abc", "quality"},
                                                        {"format=gif", "format"},
                                                        {"format=%ff", "format"},
                                                        {"subsampling=411", "subsampling"},
                                                        {"zoom=2", "zoom"},
                                                        {"motion=1&motion=1", "motion"},
                                                        {"motion=%ff%fe", "motion"}})
    c.get("frame_query_" + q, frame + "?" + q, error(400, "bad_query", field));
  // Parameter names that are not UTF-8: refused, and the field must be valid JSON text.
  c.get("frame_query_name_ff", frame + "?%ff=1", error(400, "bad_query", "*"));
  c.get("frame_query_name_c328", frame + "?%c3%28=1", error(400, "bad_query", "*"));
  c.get("frame_query_name_nul", frame + "?%00=1", error(400, "bad_query", "*"));

  const std::string hist = "/api/v1/sessions/{id}/histogram";
  for (const auto& q : {"bins=0", "bins=65537", "bins=x", "bins=1e999", "bins=-1e999", "bins=-1",
                        "bins=2.5", "bins=%ff"})
    c.get(std::string("histogram_query_") + q, hist + "?" + q, error(400, "bad_query", "bins"));
  for (const auto& q : {"channel=-1", "channel=1024", "channel=x", "channel=1e999", "channel=1"})
    c.get(std::string("histogram_query_") + q, hist + "?" + q,
          {{400}, {"bad_query", "invalid_field"}, "channel"});
  c.get("histogram_query_unknown", hist + "?extra=1", error(400, "bad_query", "extra"));
  c.get("histogram_query_name_ff", hist + "?%ff=1", error(400, "bad_query", "*"));

  const std::string bh = "/api/v1/sessions/{id}/boundary-histogram";
  for (const auto& [q, field] :
       std::vector<std::pair<std::string, std::string>>{{"threshold=101", "threshold"},
                                                        {"threshold=-1", "threshold"},
                                                        {"threshold=x", "threshold"},
                                                        {"threshold=1e999", "threshold"},
                                                        {"threshold=-1e999", "threshold"},
                                                        {"percentile=maybe", "percentile"},
                                                        {"bins=1", "bins"},
                                                        {"bins=65537", "bins"},
                                                        {"bins=1e999", "bins"},
                                                        {"smoothing=-1", "smoothing"},
                                                        {"smoothing=1e999", "smoothing"},
                                                        {"sigma=-1", "sigma"},
                                                        {"sigma=1e999", "sigma"},
                                                        {"presmooth=-1", "presmooth"},
                                                        {"sigma=1&presmooth=1", "sigma"},
                                                        {"min_prominence=x", "min_prominence"},
                                                        {"min_prominence=-1e999", "min_prominence"},
                                                        {"thin=maybe", "thin"},
                                                        {"scales=1,,2", "scales"},
                                                        {"scales=33", "scales"},
                                                        {"scales=0,1,2,3,4,5,6,7,8", "scales"},
                                                        {"scales=x", "scales"},
                                                        {"scales=1e999", "scales"},
                                                        {"colour=1", "colour"},
                                                        {"thin=%ff", "thin"}})
    c.get("boundary_query_" + q, bh + "?" + q, error(400, "bad_query", field));

  // Slice views (docs/api.md "Slice views"): fine.nrrd has 16 planes on each axis.
  const std::string slice = "/api/v1/sessions/{id}/slice";
  const Expect slice_index = {{400}, {"bad_query", "invalid_field"}, "index"};
  for (const auto& [q, e] : std::vector<std::pair<std::string, Expect>>{
           {"index=3", error(400, "bad_query", "axis")},
           {"axis=w&index=3", error(400, "bad_query", "axis")},
           {"axis=%ff&index=3", error(400, "bad_query", "axis")},
           {"axis=z", error(400, "bad_query", "index")},
           {"axis=z&index=-1", slice_index},
           {"axis=z&index=16", slice_index},
           {"axis=x&index=1e999", slice_index},
           {"axis=y&index=x", slice_index},
           {"axis=y&index=1.5", slice_index},
           {"axis=z&index=3&format=gif", error(400, "bad_query", "format")},
           {"axis=z&index=3&width=0", error(400, "bad_query", "width")},
           {"axis=z&index=3&width=5000", error(400, "bad_query", "width")},
           {"axis=z&index=3&width=1e999", error(400, "bad_query", "width")},
           {"axis=z&index=3&height=x", error(400, "bad_query", "height")},
           {"axis=z&index=3&height=-1e999", error(400, "bad_query", "height")},
           {"axis=z&index=3&extra=1", error(400, "bad_query", "extra")},
           {"axis=z&index=3&axis=x", error(400, "bad_query", "axis")},
           {"axis=z&index=3", success(200)}})
    c.get("slice_query_" + q, slice + "?" + q, e);
  c.get("openapi_query_unknown", "/api/v1/openapi.yaml?x=1", error(400, "bad_query", "x"));

  c.get("volumes_query_unknown", "/api/v1/volumes?x=1", error(400, "bad_query", "x"));
  c.get("volumes_query_name_ff", "/api/v1/volumes?%ff=1", error(400, "bad_query", "*"));
  c.get("session_query_unknown", "/api/v1/sessions/{id}?x=1", error(400, "bad_query", "x"));
  c.add("create_query_unknown", "POST /api/v1/sessions",
        test::http_request("POST", "/api/v1/sessions?x=1", kSessionScene),
        error(400, "bad_query", "x"));
  c.add("patch_query_unknown", "PATCH /api/v1/sessions/{id}",
        test::http_request("PATCH", "/api/v1/sessions/{id}?x=1", "{}"),
        error(400, "bad_query", "x"), Server::plain, true);
  c.add("delete_query_unknown", "DELETE /api/v1/sessions/{id}",
        test::http_request("DELETE", "/api/v1/sessions/{id}?x=1"), error(400, "bad_query", "x"));
  c.add("render_query_motion_2", "POST /api/v1/render",
        test::http_request("POST", "/api/v1/render?motion=2", "{}"),
        error(400, "bad_query", "motion"));
  c.add("render_query_quality_1e999", "POST /api/v1/render",
        test::http_request("POST", "/api/v1/render?quality=1e999", "{}"),
        error(400, "bad_query", "quality"));
}

void add_path_cases(Corpus& c) {
  const Expect no_route = error(404, "not_found", "path");
  const Expect bad_id = error(400, "invalid_field", "id");
  const Expect unknown_id = error(404, "not_found", "id");
  std::string segments32 = "/api/v1/sessions";
  for (int i = 0; i < 32; ++i) segments32 += "/%ff";
  std::string raw_segments32 = "/api/v1/sessions";
  for (int i = 0; i < 32; ++i) raw_segments32 += "/\xff";
  for (const auto& [name, target] : std::vector<std::pair<std::string, std::string>>{
           {"root_ff_fe", "/%ff%fe"},
           {"api_ff", "/api/v1/%ff"},
           {"api_raw_ff", "/api/v1/\xff"},
           {"raw_ff_fe_root", "/\xff\xfe"},
           {"volumes_suffix_ff", "/api/v1/volumes%ff"},
           {"sessions_32_segments_ff", segments32},
           {"sessions_32_segments_raw_ff", raw_segments32},
           {"api_nul", "/api/v1/%00"},
           {"api_c3_28", "/api/v1/%c3%28"},
           {"nothing", "/api/v1/nothing"},
           {"session_subroute", "/api/v1/sessions/{id}/nothing"},
           {"frame_extra_segment", "/api/v1/sessions/{id}/frame/extra"},
           {"api_v2", "/api/v2/volumes"}})
    c.get("path_" + name, target, no_route);
  // Ids of the wrong shape are 400 "id"; unknown ones of the right shape 404 "id".
  for (const auto& [name, id] : std::vector<std::pair<std::string, std::string>>{
           {"ff", "%ff"},
           {"raw_ff", "\xff\xfe"},
           {"c3_28", "%c3%28"},
           {"nul", "%00"},
           {"upper_case", "0123456789ABCDEF0123456789ABCDEF"},
           {"short", "0123456789abcdef"},
           {"long", std::string(33, 'a')},
           {"dotdot", ".."},
           {"utf8_ok_but_not_hex",
            "%c3%a9%c3%a9%c3%a9%c3%a9%c3%a9%c3%a9%c3%a9%c3%a9%c3%a9%c3%a9"
            "%c3%a9%c3%a9%c3%a9%c3%a9%c3%a9%c3%a9"}}) {
    for (const std::string sub : {"", "/frame", "/histogram", "/boundary-histogram"})
      c.get("id_" + name + "_get" + sub, "/api/v1/sessions/" + id + sub, bad_id);
    c.add("id_" + name + "_delete", "DELETE /api/v1/sessions/{bad}",
          test::http_request("DELETE", "/api/v1/sessions/" + id), bad_id);
    c.add("id_" + name + "_patch", "PATCH /api/v1/sessions/{bad}",
          test::http_request("PATCH", "/api/v1/sessions/" + id, "{}"), bad_id);
  }
  // "{unknown}": the fixture's id with another routing key (this server's tag, docs/api.md).
  // An id with another process's tag is unknown too on a server that is not behind a balancer
  // (no peer could have made it: a typo, not a lost server; tests/server/test_affinity.cpp has
  // the 503 session_lost of --behind-balancer).
  const std::string foreign = "ffffffff0123456789abcdef01234567";
  for (const std::string sub : {"", "/frame", "/histogram", "/boundary-histogram"}) {
    c.get("id_unknown_get" + sub, "/api/v1/sessions/{unknown}" + sub, unknown_id);
    c.get("id_foreign_get" + sub, "/api/v1/sessions/" + foreign + sub, unknown_id);
  }
  c.add("id_foreign_delete", "DELETE /api/v1/sessions/{foreign}",
        test::http_request("DELETE", "/api/v1/sessions/" + foreign), unknown_id);
  c.add("id_unknown_delete", "DELETE /api/v1/sessions/{unknown}",
        test::http_request("DELETE", "/api/v1/sessions/{unknown}"), unknown_id);
  c.add("id_unknown_patch", "PATCH /api/v1/sessions/{unknown}",
        test::http_request("PATCH", "/api/v1/sessions/{unknown}", "{}"), unknown_id);
  // Headers a frame reads: bytes that are not an ETag are no match (a frame, not an error).
  for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
           {"raw_ff", "\xff\xfe"}, {"huge", std::string(6000, 'e')}, {"empty", ""}})
    c.add("frame_if_none_match_" + name, "GET /api/v1/sessions/{id}/frame",
          test::http_request("GET", "/api/v1/sessions/{id}/frame", "", {"If-None-Match: " + value}),
          success(200));
  // A URI longer than the server takes.
  c.get("path_100k", "/api/v1/volumes?" + std::string(100000, 'a'),
        {{414, 400}, {"uri_too_long", "bad_request"}, "*"});

  // Known paths, other methods: 405 naming the method.
  const Expect not_allowed = error(405, "method_not_allowed", "method");
  for (const auto& [method, target] : std::vector<std::pair<std::string, std::string>>{
           {"PUT", "/api/v1/sessions"},
           {"PATCH", "/api/v1/sessions"},
           {"DELETE", "/api/v1/sessions"},
           {"GET", "/api/v1/sessions"},
           {"DELETE", "/api/v1/volumes"},
           {"PUT", "/api/v1/volumes"},
           {"GET", "/api/v1/render"},
           {"POST", "/healthz"},
           {"DELETE", "/metrics"},
           {"POST", "/api/v1/sessions/{id}"},
           {"PUT", "/api/v1/sessions/{id}"},
           {"DELETE", "/api/v1/sessions/{id}/frame"},
           {"DELETE", "/api/v1/sessions/{id}/histogram"},
           {"PATCH", "/api/v1/sessions/{id}/boundary-histogram"},
           {"OPTIONS", "/api/v1/volumes"}})
    c.add("method_" + method + "_" + target, method + " " + target,
          test::http_request(method, target, method == "GET" || method == "DELETE" ? "" : "{}"),
          not_allowed);
}

// Static files (--web-root): a NUL or control byte in the path is no file name. "%00.js" served
// index.html as text/javascript (the file opened up to the NUL, the type taken after it).
void add_static_cases(Corpus& c) {
  const Expect bad_path = error(400, "bad_request", "path");
  for (const auto& [name, target] :
       std::vector<std::pair<std::string, std::string>>{{"nul_js", "/index.html%00.js"},
                                                        {"nul_end", "/index.html%00"},
                                                        {"newline", "/index.html%0a"},
                                                        {"escape", "/%1bindex.html"},
                                                        {"del", "/index.html%7f"}})
    c.get("static_" + name, target, bad_path);
  c.get("static_index", "/index.html", success(200));
}

// What only a raw socket can send: broken request lines, headers and chunking.
void add_protocol_cases(Corpus& c) {
  const Expect bad_request = {{400}, {"bad_request"}, "*"};
  const std::string host = "Host: 127.0.0.1\r\nConnection: close\r\n";
  for (const auto& [name, req, e] : std::vector<std::tuple<std::string, std::string, Expect>>{
           {"http09", "GET /healthz\r\n\r\n", bad_request},
           {"bad_method",
            "FOO /healthz HTTP/1.1\r\n" + host + "\r\n",
            {{400, 405, 501}, {"bad_request", "method_not_allowed", "not_implemented"}, "*"}},
           {"lower_case_method",
            "get /healthz HTTP/1.1\r\n" + host + "\r\n",
            {{400, 405, 501}, {"bad_request", "method_not_allowed", "not_implemented"}, "*"}},
           // The start of a TLS ClientHello, NUL bytes and all (a literal alone would end at the
           // first NUL).
           {"garbage_request_line",
            std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03\r\n\r\n", 15), bad_request},
           {"no_version", "GET /healthz HTTP\r\n" + host + "\r\n", bad_request},
           {"header_without_colon", "GET /healthz HTTP/1.1\r\n" + host + "NoColonHere\r\n\r\n",
            bad_request},
           {"huge_header",
            "GET /healthz HTTP/1.1\r\n" + host + "X-Big: " + std::string(64 * 1024, 'a') +
                "\r\n\r\n",
            {{400, 431}, {"bad_request", "header_too_large", "too_large"}, "*"}},
           {"content_length_letters",
            "POST /api/v1/sessions HTTP/1.1\r\n" + host + "Content-Length: abc\r\n\r\n{}",
            {{400}, {"bad_request", "bad_json"}, "*"}},
           {"content_length_negative",
            "POST /api/v1/sessions HTTP/1.1\r\n" + host + "Content-Length: -5\r\n\r\n{}",
            {{400, 413}, {"bad_request", "bad_json", "too_large"}, "*"}},
           {"content_length_over_max_body",
            "POST /api/v1/sessions HTTP/1.1\r\n" + host + "Content-Length: 1000000000000\r\n\r\n{}",
            error(413, "too_large", "body")},
           {"sized_body_over_max_body",
            test::http_request("POST", "/api/v1/sessions", std::string(kMaxBody + 1, ' ') + "{}"),
            error(413, "too_large", "body")},
           {"chunk_size_not_hex",
            "POST /api/v1/sessions HTTP/1.1\r\n" + host +
                "Transfer-Encoding: chunked\r\n\r\nzz\r\n{}\r\n0\r\n\r\n",
            {{400, 411}, {"bad_request", "bad_json", "length_required"}, "*"}},
           {"chunk_size_huge",
            "POST /api/v1/sessions HTTP/1.1\r\n" + host +
                "Transfer-Encoding: chunked\r\n\r\nffffffffffffffff\r\n{}\r\n0\r\n\r\n",
            {{400, 411, 413}, {"bad_request", "too_large", "length_required"}, "*"}},
           {"chunked_over_max_body",
            "POST /api/v1/sessions HTTP/1.1\r\n" + host + "Transfer-Encoding: chunked\r\n\r\n" +
                [] {
                  std::string s;  // 4 chunks of 32 KiB: twice --max-body
                  for (int i = 0; i < 4; ++i) s += "8000\r\n" + std::string(0x8000, ' ') + "\r\n";
                  return s + "0\r\n\r\n";
                }(),
            {{411, 413}, {"too_large", "length_required"}, "*"}},
           {"chunked_ok",
            "POST /api/v1/sessions HTTP/1.1\r\n" + host +
                "Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n" +
                [] {
                  const std::string b = kSessionScene;
                  char len[16];
                  std::snprintf(len, sizeof len, "%zx", b.size());
                  return std::string(len) + "\r\n" + b + "\r\n0\r\n\r\n";
                }(),
            {{201, 411}, {}, ""}},
       })
    // Chunked bodies are either served within --max-body or refused whole before the body is
    // read (411 length_required, docs/api.md); either way with an answer the client can read.
    c.add("protocol_" + name, "raw", req, e);
}

// Uploads (docs/api.md "Uploads"): names are checked, what the loaders cannot read is refused.
void add_upload_cases(Corpus& c) {
  const auto upload = [&](const std::string& name, const std::string& query,
                          const std::string& body, Expect e) {
    // What the web client sends: the raw file as application/octet-stream.
    c.add("upload_" + name, "POST /api/v1/volumes",
          "POST /api/v1/volumes" + query +
              " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
              "Content-Type: application/octet-stream\r\nContent-Length: " +
              std::to_string(body.size()) + "\r\n\r\n" + body,
          std::move(e));
  };
  const Expect bad_name = {{400}, {"invalid_field", "bad_query"}, "name"};
  const std::string garbage = "not a volume at all";
  upload("no_name", "", garbage, bad_name);
  upload("name_empty", "?name=", garbage, bad_name);
  upload("name_ff", "?name=%ff%fe.nrrd", garbage, bad_name);
  upload("name_c3_28", "?name=%c3%28.tif", garbage, bad_name);
  upload("name_nul", "?name=a%00.nrrd", garbage, bad_name);
  upload("name_newline", "?name=a%0a.nrrd", garbage, bad_name);
  upload("name_hidden", "?name=.hidden.nrrd", garbage, bad_name);
  upload("name_dotdot", "?name=..", garbage, bad_name);
  upload("name_300_bytes", "?name=" + std::string(300, 'a') + ".nrrd", garbage, bad_name);
  // Printable names only (issue 23): not blank, no bidirectional controls (U+202E shows
  // "exe.tif" reversed), no Windows device names (a copy of the folder there cannot hold them).
  for (const auto& [name, query] :
       std::vector<std::pair<std::string, std::string>>{{"space", "%20"},
                                                        {"spaces_around", "%20cell.tif%20"},
                                                        {"rlo", "%E2%80%AEexe.tif"},
                                                        {"lri", "a%E2%81%A6b.tif"},
                                                        {"lrm", "a%E2%80%8Eb.tif"},
                                                        {"con", "CON.tif"},
                                                        {"con_lower", "con"},
                                                        {"lpt1", "lpt1.ome.tif"},
                                                        {"nul_device", "Nul.nrrd"}})
    upload("name_" + name, "?name=" + query, garbage, bad_name);
  upload("name_twice", "?name=a.nrrd&name=b.nrrd", garbage, {{400}, {"bad_query"}, "name"});
  upload("unknown_param", "?name=a.nrrd&x=1", garbage, error(400, "bad_query", "x"));
  upload("garbage_body", "?name=garbage.nrrd", garbage, error(400, "bad_file", "file"));
  upload("empty_body", "?name=empty.nrrd", "", {{400}, {"bad_file", "invalid_field"}, "file"});
  std::mt19937 rng(2);
  std::string noise = "NRRD0004\n";
  for (int i = 0; i < 2048; ++i) noise += static_cast<char>(rng() & 0xFF);
  upload("nrrd_magic_then_random", "?name=noise.nrrd", noise, error(400, "bad_file", "file"));
  upload("nrrd_detached_outside", "?name=detached.nrrd",
         "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\ndata file: "
         "../../../etc/passwd\n",
         {{400, 403}, {"bad_file", "forbidden"}, "*"});
  // Uploads are one file (issue 23): a detached header would read any file in the data root.
  upload("nrrd_detached_inside_root", "?name=peek.nhdr",
         "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 7 1 1\nencoding: raw\ndata file: "
         "../secret.raw\n\n",
         error(403, "forbidden", "file"));
  // A signed 16-bit NRRD with negatives (issue 23: 413, its conversion to float32 over the
  // budget the store gave it); a contrast of 33x41x25, big-endian as the report's.
  upload(
      "nrrd_int16_negative", "?name=anat_be.nrrd",
      [] {
        std::string b =
            "NRRD0004\ntype: short\ndimension: 3\nsizes: 33 41 25\nendian: big\n"
            "encoding: raw\n\n";
        for (int i = 0; i < 33 * 41 * 25; ++i) {
          const auto v = static_cast<std::uint16_t>(static_cast<std::int16_t>(i % 2000 - 1000));
          b += static_cast<char>(v >> 8);
          b += static_cast<char>(v & 0xFF);
        }
        return b;
      }(),
      success(201));
  upload("tiff_magic_then_random", "?name=noise.tif", "II*\0" + noise.substr(9),
         error(400, "bad_file", "file"));
  // A path in the name keeps only its last component (a browser's C:\\...\\cell.tif).
  upload("name_with_path_garbage", "?name=..%2f..%2fevil.nrrd", garbage,
         error(400, "bad_file", "file"));
}

// X-Ivie-Session-Key (docs/deploy.md): a balancer's routing key, 24 lower-case hex digits.
void add_session_key_cases(Corpus& c) {
  for (const auto& [name, key] :
       std::vector<std::pair<std::string, std::string>>{{"short", "abc"},
                                                        {"upper", "0123456789ABCDEF01234567"},
                                                        {"long", std::string(25, 'a')},
                                                        {"raw_ff", std::string(24, '\xff')},
                                                        {"not_hex", std::string(24, 'g')}})
    c.add("session_key_" + name, "POST /api/v1/sessions",
          test::http_request("POST", "/api/v1/sessions", kSessionScene,
                             {"X-Ivie-Session-Key: " + key}),
          {{400}, {"invalid_field", "bad_request"}, "X-Ivie-Session-Key"});
  c.add("session_key_ok", "POST /api/v1/sessions",
        test::http_request("POST", "/api/v1/sessions", kSessionScene,
                           {"X-Ivie-Session-Key: 0123456789abcdef01234567"}),
        success(201));
}

void add_token_cases(Corpus& c) {
  const Expect unauthorized = error(401, "unauthorized", "Authorization");
  for (const auto& [name, header] : std::vector<std::pair<std::string, std::string>>{
           {"missing", ""},
           {"wrong", "Authorization: Bearer nope"},
           {"bearer_only", "Authorization: Bearer"},
           {"basic", "Authorization: Basic czNjcmV0OnMzY3JldA=="},
           {"prefix", "Authorization: Bearer s3cre"},
           {"longer", "Authorization: Bearer s3crett"},
           {"raw_ff", "Authorization: Bearer \xff\xfe"},
           {"long", "Authorization: Bearer " + std::string(4000, 'x')},
           {"no_scheme", "Authorization: s3cret"}}) {
    std::vector<std::string> h;
    if (!header.empty()) h.push_back(header);
    for (const auto& [route, method, target, body] :
         std::vector<std::tuple<std::string, std::string, std::string, std::string>>{
             {"volumes", "GET", "/api/v1/volumes", ""},
             {"create", "POST", "/api/v1/sessions", kSessionScene},
             {"frame", "GET", "/api/v1/sessions/{id}/frame", ""},
             {"delete", "DELETE", "/api/v1/sessions/{id}", ""}})
      c.add("token_" + name + "_" + route, method + " " + target,
            test::http_request(method, target, body, h), unauthorized, Server::token);
  }
  c.add("token_in_query_does_not_count", "GET /api/v1/volumes",
        test::http_request("GET", "/api/v1/volumes?token=s3cret"), unauthorized, Server::token);
  c.add("token_healthz_stays_open", "GET /healthz", test::http_request("GET", "/healthz"),
        success(200), Server::token);
  c.add("token_right", "GET /api/v1/volumes",
        test::http_request("GET", "/api/v1/volumes", "", {"Authorization: Bearer s3cret"}),
        success(200), Server::token);
  // RFC 7235 section 2.1: the scheme is case-insensitive, one or more spaces before the token.
  for (const auto& [name, header] : std::vector<std::pair<std::string, std::string>>{
           {"lower_case", "Authorization: bearer s3cret"},
           {"upper_case", "Authorization: BEARER s3cret"},
           {"two_spaces", "Authorization: Bearer  s3cret"}})
    c.add("token_scheme_" + name, "GET /api/v1/volumes",
          test::http_request("GET", "/api/v1/volumes", "", {header}), success(200), Server::token);
  // Two credentials are one too many (the first won, whatever the second said).
  for (const auto& [name, second] : std::vector<std::pair<std::string, std::string>>{
           {"same", "Authorization: Bearer s3cret"}, {"wrong", "Authorization: Bearer nope"}})
    c.add(
        "token_two_headers_" + name, "GET /api/v1/volumes",
        test::http_request("GET", "/api/v1/volumes", "", {"Authorization: Bearer s3cret", second}),
        error(400, "bad_request", "Authorization"), Server::token);
}

void add_limit_cases(Corpus& c) {
  // --max-sessions 1 and the fixture's session holds it: 503 with a field ("What was seen" 7).
  c.add("too_many_sessions", "POST /api/v1/sessions",
        test::http_request("POST", "/api/v1/sessions", kSessionScene),
        error(503, "too_many_sessions", "*"), Server::full);
}

const std::vector<Case>& corpus(const fs::path& outside) {
  static const std::vector<Case> all = [&] {
    Corpus c;
    add_number_cases(c);
    add_body_syntax_cases(c);
    add_field_cases(c);
    add_volume_path_cases(c, outside);
    add_query_cases(c);
    add_path_cases(c);
    add_static_cases(c);
    add_protocol_cases(c);
    add_token_cases(c);
    add_upload_cases(c);
    add_session_key_cases(c);
    add_limit_cases(c);
    return c.cases;
  }();
  return all;
}

// ---- the server under test ---------------------------------------------------------------------

// A data root of small real volumes (NRRD read by the volume module) and hostile files.
struct DataRoot {
  fs::path base, root;
  DataRoot() {
    base = fs::temp_directory_path() / ("ivie-bad-input-" + session::random_id());
    root = base / "root";
    fs::create_directories(root / "sub");
    nrrd(root / "fine.nrrd", 0.16);
    nrrd(root / "sub" / "b.nrrd", 1.0);
    nrrd(base / "outside.nrrd", 1.0);
    fs::create_symlink(base / "outside.nrrd", root / "link-out.nrrd");
    std::ofstream(root / "README") << "not a volume";
    // "What was seen" 2: the NRRD magic line followed by random bytes.
    std::mt19937 rng(9);
    std::string noise = "NRRD0004\n";
    for (int i = 0; i < 4096; ++i) noise += static_cast<char>(rng() & 0xFF);
    std::ofstream(root / "bomb.nrrd", std::ios::binary) << noise;
    std::ofstream(root / "header-only.nrrd", std::ios::binary)
        << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 16 16\nencoding: raw\n\n";
    // Detached headers: the operator's (one whose data file is short), and one in uploads/.
    std::ofstream(root / "secret.raw", std::ios::binary) << "secret!";
    const std::string detached = "NRRD0004\ntype: uint8\ndimension: 3\nencoding: raw\n";
    std::ofstream(root / "sub" / "detached.nhdr", std::ios::binary)
        << detached << "sizes: 7 1 1\ndata file: ../secret.raw\n\n";
    std::ofstream(root / "sub" / "truncated.nhdr", std::ios::binary)
        << detached << "sizes: 8 8 8\ndata file: ../secret.raw\n\n";
    fs::create_directories(root / "uploads");
    std::ofstream(root / "uploads" / "peek.nhdr", std::ios::binary)
        << detached << "sizes: 7 1 1\ndata file: ../secret.raw\n\n";
    fs::create_directories(base / "web");
    std::ofstream(base / "web" / "index.html") << "<!doctype html><title>ivie</title>";
  }
  ~DataRoot() { fs::remove_all(base); }
  static void nrrd(const fs::path& p, double spacing) {
    std::ofstream out(p, std::ios::binary);
    out << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 16 16\nspacings: " << spacing << " "
        << spacing << " " << spacing << "\nencoding: raw\n\n";
    for (int i = 0; i < 16 * 16 * 16; ++i) out << static_cast<char>((i * 7) & 0xFF);
  }
};

// The real loaders and chain evaluator (so a physical sigma meets a real spacing), a fake
// renderer (fast, no GL needed), and a small "demo".
http::Services services(test::FakeStats& stats) {
  http::Services s = test::fake_services(stats);
  s.volumes = store::default_source();
  s.volumes.demo = [] { return test::ramp_volume({16, 16, 16}, "demo"); };
  s.chain = pipeline::evaluator_runner(std::make_shared<filters::ChainEvaluator>(64u << 20));
  return s;
}

http::Options options(const DataRoot& data, Server kind) {
  http::Options o;
  o.data_root = data.root;
  o.web_root = data.base / "web";
  o.max_body_bytes = kMaxBody;
  o.max_sessions = kind == Server::full ? 1 : 8;
  if (kind == Server::token) o.token = kToken;
  return o;
}

std::string auth(Server kind) {
  return kind == Server::token ? std::string("Authorization: Bearer ") + kToken : "";
}

// Creates the fixture's session; returns its id.
std::string create_session(int port, Server kind) {
  std::vector<std::string> h;
  if (kind == Server::token) h.push_back(auth(kind));
  const auto a = test::parse_answers(
      test::exchange(port, test::http_request("POST", "/api/v1/sessions", kSessionScene, h)));
  if (a.empty() || a[0].status != 201) return "";
  return json::parse(a[0].body)["id"];
}

// "" when `a` meets `e`, otherwise what is wrong.
std::string mismatch(const std::vector<test::Answer>& answers, const Expect& e) {
  if (answers.empty()) return "no HTTP answer (connection closed or timed out)";
  const test::Answer& a = answers[0];
  std::string got = "status " + std::to_string(a.status);
  if (!e.statuses.count(a.status)) return got + ": " + test::printable(a.body, 200);
  if (e.codes.empty()) return "";
  if (a.header("content-type") != "application/json")
    return got + ", Content-Type '" + a.header("content-type") + "': " + test::printable(a.body);
  json j;
  try {
    j = json::parse(a.body);  // throws on invalid UTF-8 too
  } catch (const std::exception& x) {
    return got + ", body not JSON (" + x.what() + "): " + test::printable(a.body);
  }
  const json& err = j.contains("error") ? j["error"] : json();
  if (!err.is_object() || !err["code"].is_string() || !err["field"].is_string() ||
      !err["message"].is_string())
    return got + ", no {error:{code,message,field}}: " + test::printable(a.body);
  const std::string code = err["code"], field = err["field"], message = err["message"];
  got += " " + code + " field=" + test::printable(field);
  if (!e.codes.count(code)) return got;
  if (field.empty() || (e.field != "*" && field != e.field)) return got;
  if (message.empty()) return got + " (empty message)";
  return "";
}

void report(const Case& c, const std::string& what) {
  const char* path = std::getenv("IVIE_BAD_INPUT_REPORT");
  if (!path) return;
  std::FILE* f = std::fopen(path, "a");
  if (!f) return;
  std::fprintf(f, "%s\t%s\t%s\texpected %s\tgot %s\n", c.name.c_str(), c.route.c_str(),
               test::printable(c.request, 120).c_str(), describe(c.expect).c_str(), what.c_str());
  std::fclose(f);
}

DataRoot& data_root() {
  static DataRoot d;
  return d;
}

// Cases print as their names.
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

// One server of each kind for the whole corpus (a server per case would cost ~250 ms of start
// and stop each); every case gets a fresh session and deletes it, so cases do not interact
// except through what a bad input might leave broken, which the /healthz check then shows.
class BadInput : public ::testing::TestWithParam<Case> {
 public:
  static test::Running& server(Server kind) {
    auto& s = servers()[kind];
    if (!s) s = std::make_unique<test::Running>(options(data_root(), kind), services(stats()));
    return *s;
  }
  static void TearDownTestSuite() { servers().clear(); }

 private:
  static test::FakeStats& stats() {
    static test::FakeStats s;
    return s;
  }
  static std::map<Server, std::unique_ptr<test::Running>>& servers() {
    static std::map<Server, std::unique_ptr<test::Running>> s;
    return s;
  }
};

// DELETEs a session (with the token where the server needs it).
void delete_session(int port, Server kind, const std::string& id) {
  std::vector<std::string> h;
  if (kind == Server::token) h.push_back(auth(kind));
  test::exchange(port, test::http_request("DELETE", "/api/v1/sessions/" + id, "", h));
}

TEST_P(BadInput, AnswersAsExpectedAndKeepsServing) {
  const Case& c = GetParam();
  const bool known = kKnownFailures.count(c.name) > 0, crash = kKnownCrashes.count(c.name) > 0;
  if (crash && !strict())
    GTEST_SKIP() << "known crash (issue 9), not run; expected " << describe(c.expect);
  const int port = server(c.server).port();
  const std::string id = create_session(port, c.server);
  ASSERT_FALSE(id.empty()) << "the fixture's session could not be made";
  std::string request = c.request;
  for (auto at = request.find("{id}"); at != std::string::npos; at = request.find("{id}"))
    request.replace(at, 4, id);
  const std::string unknown = id.substr(0, 8) + std::string(24, id[8] == '0' ? '1' : '0');
  for (auto at = request.find("{unknown}"); at != std::string::npos; at = request.find("{unknown}"))
    request.replace(at, 9, unknown);

  const auto answers = test::parse_answers(test::exchange(port, request));
  std::string what = mismatch(answers, c.expect);
  // No answer names the server's own folders (issue 23: "/.../root/uploads/../x.raw: truncated"):
  // paths are given relative to the data root.
  if (!answers.empty() && answers[0].body.find(data_root().base.string()) != std::string::npos)
    what += (what.empty() ? "" : "; ") + std::string("the answer names the server's folder: ") +
            test::printable(answers[0].body);
  if (!answers.empty() && answers[0].status == 201) try {
      delete_session(port, c.server, json::parse(answers[0].body)["id"]);
    } catch (const std::exception&) {
    }
  // Whatever the answer, the server keeps serving.
  const auto health = test::parse_answers(
      test::exchange(port, test::http_request("GET", "/healthz"), test::Millis(2000)));
  if (health.empty() || health[0].status != 200)
    what += (what.empty() ? "" : "; ") + std::string("then /healthz did not answer 200");
  if (c.session_unchanged) {
    // A refused PATCH applies nothing, and the session still renders (not a 400 every frame).
    // (Only plain-server cases check this: no token needed.)
    const auto g = test::parse_answers(
        test::exchange(port, test::http_request("GET", "/api/v1/sessions/" + id)));
    const bool refused = !c.expect.codes.empty();
    if (refused && (g.empty() || g[0].header("x-ivie-scene-version") != "1"))
      what += (what.empty() ? "" : "; ") + std::string("the refused PATCH changed the session");
    const auto f = test::parse_answers(
        test::exchange(port, test::http_request("GET", "/api/v1/sessions/" + id + "/frame")));
    if (f.empty() || f[0].status != 200)
      what += (what.empty() ? "" : "; ") + std::string("then the session's frame is ") +
              (f.empty() ? "no answer"
                         : std::to_string(f[0].status) + " " + test::printable(f[0].body));
  }
  delete_session(port, c.server, id);
  if (!what.empty()) report(c, what);
  if (what.empty()) {
    if (known || crash)
      std::printf("[ NOTE ] %s passes now: remove it from kKnownFailures/kKnownCrashes\n",
                  c.name.c_str());
    return;
  }
  if ((known || crash) && !strict())
    GTEST_SKIP() << "known failure (issue 9): expected " << describe(c.expect) << ", got " << what;
  ADD_FAILURE() << c.route << " " << test::printable(c.request) << "\n  expected "
                << describe(c.expect) << "\n  got " << what;
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInput,
                         ::testing::ValuesIn(corpus(data_root().base / "outside.nrrd")),
                         [](const ::testing::TestParamInfo<Case>& i) { return i.param.name; });

}  // namespace

// ---- raw-socket cases that need more than one answer -------------------------------------------

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// The kernel's count of connection attempts dropped at a listening socket (TcpExt ListenDrops in
// /proc/net/netstat, for this network namespace: a full backlog among them); -1 where unknown.
long long listen_drops() {
  std::ifstream f("/proc/net/netstat");
  std::string names, values;
  while (std::getline(f, names) && std::getline(f, values)) {
    if (names.rfind("TcpExt:", 0) != 0) continue;
    std::istringstream n(names), v(values);
    for (std::string name, value; n >> name && v >> value;)
      if (name == "ListenDrops") return std::stoll(value);
  }
  return -1;
}

// Whether a failure `what` of the test `name` is a known one to skip (same rules as the
// corpus's).
bool known_failure(const std::string& name, const std::string& what) {
  return !what.empty() && (kKnownFailures.count(name) || kKnownCrashes.count(name)) && !strict();
}

}  // namespace

TEST(RawHttp, PipelinedRequestsAreServedOrRefusedCleanly) {
  test::FakeStats stats;
  test::Running s(options(data_root(), Server::plain), services(stats));
  const std::string two =
      "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
      "GET /api/v1/volumes HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
  const auto a = test::parse_answers(test::exchange(s.port(), two));
  // Served: both answered, in order. Refused cleanly: the first answered with
  // "Connection: close" and nothing else. Dropping the second silently is neither.
  const bool served = a.size() == 2 && a[0].status == 200 && a[1].status == 200 &&
                      a[1].body.find("\"volumes\"") != std::string::npos;
  const bool refused = a.size() == 1 && a[0].status == 200 && a[0].header("connection") == "close";
  std::string what;
  if (!served && !refused)
    what = std::to_string(a.size()) + " answers" +
           (a.empty() ? ""
                      : ", first " + std::to_string(a[0].status) + " connection '" +
                            a[0].header("connection") + "'");
  if (known_failure("RawHttp_Pipelined", what)) GTEST_SKIP() << "known failure (issue 9): " << what;
  EXPECT_TRUE(what.empty()) << what;
}

// A request answered before its body is read leaves the body in the connection, and the library
// read it as the start of the next request: a keep-alive client's next request was answered 400
// after the library's 5 s read timeout. Here a Range the library cannot parse is answered 416
// before the body is read; the body is dropped and the next request answered as sent.
TEST(RawHttp, ARequestAnsweredBeforeItsBodyLeavesTheConnectionUsable) {
  test::FakeStats stats;
  test::Running s(options(data_root(), Server::plain), services(stats));
  const std::string body = kSessionScene;
  const std::string two =
      "POST /api/v1/sessions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
      "Range: bytes=x-\r\nContent-Length: " +
      std::to_string(body.size()) + "\r\n\r\n" + body +
      "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
  const auto x = test::exchange_timed(s.port(), two);
  const auto a = test::parse_answers(x.raw);
  ASSERT_EQ(a.size(), 2u) << (a.empty() ? "no answer" : test::printable(a[0].body));
  EXPECT_EQ(a[0].status, 416) << a[0].body;
  EXPECT_EQ(a[1].status, 200) << a[1].body;
  EXPECT_NE(a[1].body.find("\"status\""), std::string::npos) << a[1].body;
  // The second answer follows the first at once (a healthz answer takes milliseconds, hundreds
  // under TSan on a loaded machine); the mis-read waited for the library's 5 s read timeout.
  EXPECT_LT(x.ms_after_first, 2500);
}

// An answer that says "Connection: close" (here the token check's 401 on a request with a body,
// whose body is not read) ends the connection, as RFC 9112 section 9.6 requires of the server:
// the library kept reading it, and the unread body spoiled the next request (a 400).
TEST(RawHttp, AnAnswerThatSaysCloseEndsTheConnection) {
  test::FakeStats stats;
  test::Running s(options(data_root(), Server::token), services(stats));
  const std::string body = kSessionScene;
  const std::string two =
      "POST /api/v1/sessions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
      "Content-Length: " +
      std::to_string(body.size()) + "\r\n\r\n" + body +
      "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  const auto x = test::exchange_timed(s.port(), two);
  const auto a = test::parse_answers(x.raw);
  ASSERT_EQ(a.size(), 1u) << "one answer, then the end of the connection; got " << a.size()
                          << (a.size() > 1 ? ", the second " + std::to_string(a[1].status) : "");
  EXPECT_EQ(a[0].status, 401) << a[0].body;
  EXPECT_EQ(a[0].header("connection"), "close");
  // Closed at once after the answer (100 ms of quiet); kept open, the read would have lasted
  // until the exchange's own limit, 5 s from the start. A CI run under TSan took 2.5 s from the
  // start, most of it before the answer: the bound is on the time after it.
  EXPECT_LT(x.ms_after_first, 2500);
}

TEST(RawHttp, RangeOnAFrameIsServedCorrectlyOrIgnored) {
  test::FakeStats stats;
  test::Running s(options(data_root(), Server::plain), services(stats));
  const std::string id = create_session(s.port(), Server::plain);
  ASSERT_FALSE(id.empty());
  const std::string url = "/api/v1/sessions/" + id + "/frame?format=png";
  const auto full = test::parse_answers(test::exchange(s.port(), test::http_request("GET", url)));
  ASSERT_EQ(full.size(), 1u);
  ASSERT_EQ(full[0].status, 200);
  ASSERT_GT(full[0].body.size(), 11u);
  std::string what;
  const auto part = test::parse_answers(
      test::exchange(s.port(), test::http_request("GET", url, "", {"Range: bytes=0-10"})));
  // 206 with exactly bytes 0..10 and a Content-Range, or 200 with the whole frame (Range is
  // optional for a server); anything else (200 with 11 bytes: "What was seen" 7) is wrong.
  if (part.empty()) {
    what = "no answer to Range: bytes=0-10";
  } else if (part[0].status == 206) {
    if (part[0].body != full[0].body.substr(0, 11) ||
        part[0].header("content-range") != "bytes 0-10/" + std::to_string(full[0].body.size()))
      what = "206 with the wrong bytes or Content-Range '" + part[0].header("content-range") + "'";
  } else if (part[0].status != 200 || part[0].body != full[0].body ||
             !part[0].header("content-range").empty()) {
    what = "Range: bytes=0-10 got " + std::to_string(part[0].status) + " with " +
           std::to_string(part[0].body.size()) + " of " + std::to_string(full[0].body.size()) +
           " bytes";
  }
  const auto beyond = test::parse_answers(
      test::exchange(s.port(), test::http_request("GET", url, "", {"Range: bytes=99999999-"})));
  // Unsatisfiable: the whole frame (ignored) or a 416 JSON error naming the Range header.
  if (beyond.empty()) {
    what += "; no answer to an unsatisfiable Range";
  } else if (beyond[0].status == 416) {
    const std::string m = mismatch(
        beyond, {{416}, {"range_not_satisfiable", "invalid_range", "bad_request"}, "Range"});
    if (!m.empty()) what += "; unsatisfiable Range: " + m;
  } else if (beyond[0].status != 200 || beyond[0].body != full[0].body) {
    what += "; unsatisfiable Range got " + std::to_string(beyond[0].status) + " " +
            test::printable(beyond[0].body, 80);
  }
  if (known_failure("RawHttp_Range", what)) GTEST_SKIP() << "known failure (issue 9): " << what;
  EXPECT_TRUE(what.empty()) << what;
}

TEST(RawHttp, ABurstOf64ConnectsIsAnsweredWithoutResets) {
  test::FakeStats stats;
  test::Running s(options(data_root(), Server::plain), services(stats));
  constexpr int kClients = 64;
  std::vector<int> status(kClients, 0);
  std::vector<double> ms(kClients, 0);
  const long long drops_before = listen_drops();
  std::vector<std::thread> threads;
  for (int i = 0; i < kClients; ++i)
    threads.emplace_back([&, i] {
      const auto t = Clock::now();
      const auto a = test::parse_answers(
          test::exchange(s.port(), test::http_request("GET", "/healthz"), test::Millis(5000)));
      status[static_cast<std::size_t>(i)] = a.empty() ? 0 : a[0].status;
      ms[static_cast<std::size_t>(i)] = ms_since(t);
    });
  for (auto& t : threads) t.join();
  const long long drops = drops_before < 0 ? 0 : listen_drops() - drops_before;
  const int ok = static_cast<int>(std::count(status.begin(), status.end(), 200));
  const double slowest = *std::max_element(ms.begin(), ms.end());
  std::printf("burst of %d: %d answered 200, slowest %.0f ms, %lld dropped at the backlog%s\n",
              kClients, ok, slowest, drops, drops_before < 0 ? " (not known here)" : "");
  std::string what;
  // Every connect is answered (within the exchange's 5 s), and none was dropped by a full listen
  // backlog: the kernel's own count, not the 1 s a dropped SYN waits for its retry, which a busy
  // machine could also take. (The count is the namespace's: another process's overflow at the
  // same instant would show here too.)
  if (ok != kClients || drops > 0)
    what = std::to_string(ok) + "/" + std::to_string(kClients) + " answered 200, " +
           std::to_string(drops) + " dropped at the backlog, slowest " +
           std::to_string(static_cast<int>(slowest)) + " ms";
  if (known_failure("RawHttp_Burst", what)) GTEST_SKIP() << "known failure (issue 9): " << what;
  EXPECT_TRUE(what.empty()) << what;
}

TEST(SlowClients, HealthzAnswersWhile200ClientsTrickle) {
  const auto start = Clock::now();
  test::FakeStats stats;
  test::Running s(options(data_root(), Server::plain), services(stats));
  // 100 clients trickle a request one byte a second; 100 sent half a request and went quiet
  // ("What was seen" 6). Declared after the server: closed before it stops.
  constexpr int kSlow = 200;
  std::vector<test::Socket> slow;
  for (int i = 0; i < kSlow; ++i) slow.push_back(test::start_connect(s.port()));
  const std::string trickle =
      "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: " + std::string(64, 'a');
  const std::string half = "POST /api/v1/sessions HTTP/1.1\r\nContent-Length: 10000\r\n\r\n{";
  std::atomic<bool> done{false};
  std::thread trickler([&] {
    std::vector<std::size_t> sent(kSlow, 0);
    for (int tick = 0; !done; ++tick) {
      for (std::size_t i = 0; i < slow.size(); ++i) {
        if (i % 2 == 1 && sent[i] > 0) continue;  // half-sent: once
        const std::string_view rest =
            i % 2 == 1 ? std::string_view(half)
                       : std::string_view(trickle).substr(std::min(sent[i], trickle.size() - 1), 1);
        const ssize_t n = ::send(slow[i].fd(), rest.data(), rest.size(), MSG_NOSIGNAL);
        if (n > 0) sent[i] += static_cast<std::size_t>(n);
      }
      for (int k = 0; k < 10 && !done; ++k) std::this_thread::sleep_for(test::Millis(100));
    }
  });
  std::this_thread::sleep_for(test::Millis(1500));  // let every slow client connect and start
  std::vector<double> latencies;
  int failures = 0;
  while (ms_since(start) < 10000) {
    const auto t = Clock::now();
    const auto a = test::parse_answers(
        test::exchange(s.port(), test::http_request("GET", "/healthz"), test::Millis(5000)));
    latencies.push_back(ms_since(t));
    if (a.empty() || a[0].status != 200) ++failures;
    std::this_thread::sleep_for(test::Millis(250));
  }
  done = true;
  trickler.join();
  slow.clear();
  const double worst = *std::max_element(latencies.begin(), latencies.end());
  std::printf("%zu /healthz probes with %d slow clients: %d failed, slowest %.0f ms\n",
              latencies.size(), kSlow, failures, worst);
  // A probe fails when it has no answer within 5 s: a hundred times the slowest seen on the
  // 2-core machine (44 ms), and far below the 30 s a request held behind the slow clients
  // would wait for their request timeout. The latencies are printed, not bounded.
  std::string what;
  if (failures > 0)
    what = std::to_string(failures) + " of " + std::to_string(latencies.size()) +
           " probes failed, slowest " + std::to_string(static_cast<int>(worst)) + " ms";
  if (known_failure("SlowClients_Healthz", what))
    GTEST_SKIP() << "known failure (issue 9): " << what;
  EXPECT_TRUE(what.empty()) << what;
}

TEST(SlowClients, ATricklingClientIsCutOffAfterTheRequestTimeout) {
  // --request-timeout is the whole request's deadline, not a per-byte one ("What was seen" 6 in
  // issue 9): a client sending a header byte every 250 ms never stalls for the library's 5 s
  // read timeout, so without a total deadline it would hold its thread for ever.
  http::Options o = options(data_root(), Server::plain);
  o.request_timeout = std::chrono::milliseconds(2000);
  test::FakeStats stats;
  test::Running s(o, services(stats));
  const auto start = Clock::now();
  test::Socket c = test::start_connect(s.port());
  ASSERT_TRUE(test::wait_writable(c, start + test::Millis(2000)));
  const std::string head = "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ";
  ASSERT_TRUE(test::send_all(c, head, start + test::Millis(2000)));
  double closed_after = -1;
  std::string answer;
  // Up to 20 s: ten times the timeout (2 s), only to end a test whose client is never cut off.
  while (ms_since(start) < 20000) {
    if (::send(c.fd(), "a", 1, MSG_NOSIGNAL) != 1) {
      closed_after = ms_since(start);
      break;
    }
    pollfd p{c.fd(), POLLIN, 0};
    if (::poll(&p, 1, 250) > 0) {  // an answer (408) or the close itself
      char buf[4096];
      const ssize_t n = ::recv(c.fd(), buf, sizeof buf, 0);
      if (n > 0) answer.append(buf, static_cast<std::size_t>(n));
      closed_after = ms_since(start);
      break;
    }
  }
  std::printf("trickling client cut off after %.0f ms (%s)\n", closed_after,
              answer.empty() ? "closed" : test::printable(answer, 80).c_str());
  std::string what;
  // Not before the deadline (1.5 s: a little under the 2 s, for timer granularity; a busy
  // machine only cuts it later), and at all.
  if (closed_after < 0) {
    what = "still connected after 20 s of trickling";
  } else if (closed_after < 1500) {
    what = "cut off after " + std::to_string(static_cast<int>(closed_after)) +
           " ms, before the 2 s request timeout";
  }
  if (known_failure("SlowClients_Trickle", what))
    GTEST_SKIP() << "known failure (issue 9): " << what;
  EXPECT_TRUE(what.empty()) << what;
}
