// Who may use the API: the credentials, /?token= exchanged for a cookie, each /api/ call's
// identity and the access link. Depends on: cpp-httplib, server/auth, http/{answers,detail}.
#include <httplib.h>
#include <unistd.h>

#include "server/http/answers.h"
#include "server/http/app.h"
#include "server/http/detail.h"

namespace ivie::http {

namespace detail {

thread_local std::optional<auth::Identity> t_who;

session::SessionTable::Owner owner() { return t_who ? t_who->name : std::string("-"); }

std::vector<auth::Credential> credentials(const Options& o, std::string& generated) {
  std::vector<auth::Credential> c;
  if (!o.token.empty()) c.push_back({o.token, auth::Role::viewer});
  if (!o.upload_token.empty()) c.push_back({o.upload_token, auth::Role::editor});
  if (!o.token_file.empty())
    for (auto& f : auth::read_token_file(o.token_file.string())) c.push_back(std::move(f));
  if (o.no_auth && !c.empty())
    throw UserError("invalid_field", "--no-auth",
                    "--no-auth: cannot be combined with --token, --upload-token or --token-file");
  if (c.empty() && !o.no_auth && !auth::loopback(o.host)) {
    generated = auth::random_token();
    c.push_back({generated, auth::Role::editor});
  }
  return c;
}

}  // namespace detail

using namespace detail;

namespace {

// The query parameter `name` of the URL itself (not of a form body), or "".
std::string url_param(const httplib::Request& req, const std::string& name) {
  const auto q = req.target.find('?');
  if (q == std::string::npos) return "";
  httplib::Params params;
  httplib::detail::parse_query_text(req.target.substr(q + 1), params);
  const auto it = params.find(name);
  return it == params.end() ? "" : it->second;
}

}  // namespace

void App::exchange_token(const httplib::Request& req, httplib::Response& res) {
  res.set_header("Cache-Control", "no-store");
  res.set_header("Referrer-Policy", "no-referrer");  // the token must not travel on in a Referer
  if (gate_->open()) {  // nothing to exchange: just the token out of the address bar
    res.set_redirect("/", 303);
    return;
  }
  const auto who = gate_->check_token(url_param(req, "token"));
  if (!who) {
    metrics_.add("ivie_auth_refused_total", {{"status", "401"}});
    // A browser gets the client's token page saying so; a script the JSON error.
    if (req.get_header_value("Accept").find("text/html") != std::string::npos)
      return res.set_redirect("/#token-rejected", 303);
    send_error(res, {401, "unauthorized",
                     "the token in the link is not one this server accepts; ask for a new link",
                     "token"});
    return;
  }
  if (options_.behind_tls && req.get_header_value("X-Forwarded-Proto") == "http") {
    // The cookie would be Secure and never come back over http: say so instead.
    send_error(res, {403, "forbidden",
                     "this server is behind TLS (--behind-tls): open the link with https://",
                     "X-Forwarded-Proto"});
    return;
  }
  t_who = who;  // for the log line
  res.set_header("Set-Cookie", auth::set_cookie(auth::kCookie, gate_->issue_cookie(*who),
                                                options_.cookie_ttl, options_.behind_tls));
  res.set_redirect("/", 303);
}

std::optional<HttpError> App::authenticate(const httplib::Request& req) {
  // Which of two would count is anyone's guess (a proxy may add one): neither does.
  if (req.get_header_value_count("Authorization") > 1)
    return HttpError{400, "bad_request", "Authorization: given more than once (send one)",
                     "Authorization"};
  if (gate_->open()) {
    t_who = auth::Identity{"open", auth::Role::editor};
  } else if (req.has_header("Authorization")) {
    const std::string header = req.get_header_value("Authorization");  // the token views it
    if (const auto token = auth::bearer_token(header)) t_who = gate_->check_token(*token);
    if (!t_who)
      return HttpError{401, "unauthorized",
                       "Authorization: not a token this server accepts (Bearer TOKEN)",
                       "Authorization"};
  } else if (const std::string c = auth::cookie_value(req.get_header_value("Cookie"), auth::kCookie);
             !c.empty()) {
    t_who = gate_->check_cookie(c);
    if (!t_who)
      return HttpError{401, "unauthorized",
                       "Cookie: the browser's session has expired or the server restarted; open "
                       "the link with ?token= again",
                       "Cookie"};
  } else {
    return HttpError{401, "unauthorized",
                     "this server needs a token: open /?token=TOKEN in a browser, or send "
                     "Authorization: Bearer TOKEN",
                     "Authorization"};
  }
  if (req.method == "POST" && req.path == "/api/v1/volumes" && t_who->role != auth::Role::editor)
    return HttpError{403, "forbidden",
                     "Authorization: this token may render and explore only; uploading needs an "
                     "editor token (--upload-token)",
                     "Authorization"};
  if (req.method == "DELETE" && req.path.rfind(kUploadPrefix, 0) == 0 &&
      t_who->role != auth::Role::editor)
    return HttpError{403, "forbidden",
                     "Authorization: this token may render and explore only; deleting an upload "
                     "needs an editor token (--upload-token)",
                     "Authorization"};
  return std::nullopt;
}

std::string App::access_url(int port) const {
  std::string host = options_.host;
  if (host.empty() || host == "0.0.0.0" || host == "::") {
    char name[256] = {};
    host = ::gethostname(name, sizeof name - 1) == 0 && name[0] ? name : "localhost";
  } else if (host.find(':') != std::string::npos) {
    host = "[" + host + "]";  // an IPv6 address
  }
  std::string url = "http://" + host + ":" + std::to_string(port) + "/";
  if (!generated_token_.empty()) url += "?token=" + generated_token_;
  return url;
}

}  // namespace ivie::http
