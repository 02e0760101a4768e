// Volume uploads: name hygiene, the quota, streaming to a temporary file, validation by loading,
// deletion.
// Depends on: cpp-httplib, nlohmann-json, renderer/core (errors).
#include "server/upload/upload.h"

#include <httplib.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <optional>

#include "renderer/core/errors.h"

namespace ivie::upload {

namespace fs = std::filesystem;

namespace {
constexpr const char* kPartial = ".incoming-";  // temporary files; never a cleaned name
constexpr std::size_t kMaxNameBytes = 200;      // well below NAME_MAX (255) with "-NN" added

std::string mib(std::size_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MiB", static_cast<double>(bytes) / 1048576.0);
  return buf;
}

// Code points that change how the text around them is shown, not shown themselves: the
// bidirectional controls (U+202E makes "\u202eexe.tif" read "fit.exe") and the line and
// paragraph separators.
bool invisible_control(std::uint32_t cp) {
  return cp == 0x061c || cp == 0x200e || cp == 0x200f || (cp >= 0x2028 && cp <= 0x202e) ||
         (cp >= 0x2066 && cp <= 0x2069);
}

// True when `s` is well-formed UTF-8 (no overlong forms, surrogates or code points > U+10FFFF)
// without control characters, C0, C1 or invisible_control().
bool plain_utf8(const std::string& s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7f) return false;
    if (c < 0x80) {
      ++i;
      continue;
    }
    const int n = c >= 0xf0 ? 3 : c >= 0xe0 ? 2 : c >= 0xc2 ? 1 : -1;
    if (n < 0 || c > 0xf4 || i + static_cast<std::size_t>(n) >= s.size()) return false;
    std::uint32_t cp = c & (0x3fu >> n);
    for (int k = 1; k <= n; ++k) {
      const auto d = static_cast<unsigned char>(s[i + static_cast<std::size_t>(k)]);
      if ((d & 0xc0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3fu);
    }
    const std::uint32_t min = n == 1 ? 0x80 : n == 2 ? 0x800 : 0x10000;
    if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff) || (cp >= 0x80 && cp < 0xa0) ||
        invisible_control(cp))
      return false;
    i += static_cast<std::size_t>(n) + 1;
  }
  return true;
}

// CON, PRN, AUX, NUL, COM1-9 and LPT1-9, whatever the case, alone or before an extension: Windows
// opens the device for such a name, so a copy of the folder there (a share, a backup) cannot
// hold the file.
bool windows_device(const std::string& name) {
  std::string stem = name.substr(0, name.find('.'));
  for (char& c : stem) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (stem == "con" || stem == "prn" || stem == "aux" || stem == "nul") return true;
  return stem.size() == 4 && (stem.rfind("com", 0) == 0 || stem.rfind("lpt", 0) == 0) &&
         stem[3] >= '1' && stem[3] <= '9';
}

bool partial(const fs::path& p) { return p.filename().string().rfind(kPartial, 0) == 0; }

// Bytes of the finished files below `dir` (temporary files are counted by reservations).
std::size_t finished_bytes(const fs::path& dir) {
  std::size_t n = 0;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    std::error_code e2;
    if (it->is_regular_file(e2) && !partial(it->path())) n += it->file_size(e2);
  }
  return n;
}

// The loader's message without the store's "volume.path: " prefix: the upload names "file".
std::string without_field(std::string message) {
  const std::string prefix = "volume.path: ";
  if (message.rfind(prefix, 0) == 0) message.erase(0, prefix.size());
  return message;
}
}  // namespace

std::string clean_name(const std::string& raw, const std::string& field) {
  const auto slash = raw.find_last_of("/\\");
  const std::string name = slash == std::string::npos ? raw : raw.substr(slash + 1);
  if (name.empty()) throw field_error(field, "the file needs a name, e.g. cell.tif");
  if (name.find('\0') != std::string::npos || !plain_utf8(name))
    throw field_error(field,
                      "a file name must be UTF-8 text without control characters (bidirectional "
                      "controls included)");
  if (name.front() == '.') throw field_error(field, "a file name must not start with '.'");
  if (name.front() == ' ' || name.back() == ' ')
    throw field_error(field, "a file name must not start or end with a space");
  if (windows_device(name))
    throw field_error(field, "'" + name +
                                 "' is a device name on Windows (CON, PRN, AUX, NUL, "
                                 "COM1-9, LPT1-9): choose another name");
  if (name.size() > kMaxNameBytes)
    throw field_error(
        field, "a file name must be at most " + std::to_string(kMaxNameBytes) + " bytes long");
  return name;
}

std::string free_name(const std::string& name,
                      const std::function<bool(const std::string&)>& taken) {
  const auto dot = name.find('.', 1);
  const std::string stem = name.substr(0, dot);
  const std::string ext = dot == std::string::npos ? "" : name.substr(dot);
  std::string candidate = name;
  for (int k = 2; taken(candidate); ++k) candidate = stem + "-" + std::to_string(k) + ext;
  return candidate;
}

Uploads::Uploads(fs::path data_root, std::size_t quota, Validate validate, std::size_t owner_quota)
    : quota_(quota), validate_(std::move(validate)), owner_quota_(owner_quota) {
  if (!data_root.empty()) {
    std::error_code ec;
    root_ = fs::weakly_canonical(fs::absolute(data_root), ec);
  }
}

fs::path Uploads::folder() const {
  const fs::path dir = root_ / kFolder;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec)
    throw std::runtime_error(std::string("cannot create the upload folder ") + kFolder +
                             " in the data root: " + ec.message());
  // A symlinked "uploads" that leads out of the data root would write outside it.
  const fs::path real = fs::weakly_canonical(dir, ec);
  if (ec || real.parent_path() != root_)
    throw UserError("forbidden", "--data-root",
                    "the server's upload folder leads outside its data root");
  return real;
}

std::size_t Uploads::used_locked() const {
  std::size_t n = root_.empty() ? 0 : finished_bytes(root_ / kFolder);
  for (const auto& [id, r] : reserved_) n += r.bytes;
  return n;
}

std::size_t Uploads::used() const {
  const std::lock_guard lock(mutex_);
  return used_locked();
}

std::size_t Uploads::used_by_locked(const std::string& owner) const {
  std::size_t n = 0;
  if (const auto it = owned_.find(owner); it != owned_.end())
    for (const auto& [name, bytes] : it->second) {
      std::error_code ec;
      if (fs::is_regular_file(root_ / kFolder / name, ec)) n += bytes;
    }
  for (const auto& [id, r] : reserved_)
    if (r.owner == owner) n += r.bytes;
  return n;
}

std::size_t Uploads::used_by(const std::string& owner) const {
  const std::lock_guard lock(mutex_);
  return used_by_locked(owner);
}

std::size_t Uploads::room_locked(const std::string& owner) const {
  std::size_t room = quota_ - std::min(quota_, used_locked());
  if (owner_quota_ > 0)
    room = std::min(room, owner_quota_ - std::min(owner_quota_, used_by_locked(owner)));
  return room;
}

std::string Uploads::remove(const std::string& name) {
  // The same refusals as an upload's: a server that takes no uploads deletes none either (an
  // operator who turned them off may have put files of their own in the folder).
  if (root_.empty())
    throw UserError("forbidden", "--data-root",
                    "this server has no data folder with uploads (start it with --data-root)");
  if (quota_ == 0)
    throw UserError("forbidden", "--upload-quota", "uploads are turned off on this server");
  // A name that clean_name() would shorten ("../x", "/etc/x", "a/b") is a path, not an upload's
  // name: refused rather than trimmed, so that a request never deletes another file than it named.
  if (clean_name(name, "name") != name)
    throw field_error("name",
                      "give the upload's file name (uploads/NAME in GET /api/v1/volumes), "
                      "not a path");
  const fs::path file = folder() / name;  // folder() refuses an "uploads" that leads out
  const std::lock_guard lock(mutex_);
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(file, ec);
  if (fs::is_symlink(st))
    throw UserError("forbidden", "name",
                    "name: '" + name + "' is a link, not an upload (uploads are never links)");
  const auto unknown = [&] {
    return UserError("not_found", "name", "name: no upload named '" + name + "'");
  };
  if (ec || !fs::is_regular_file(st)) throw unknown();
  const bool removed = fs::remove(file, ec);
  if (ec)
    throw std::runtime_error("cannot delete " + std::string(kFolder) + "/" + name + ": " +
                             ec.message());
  if (!removed) throw unknown();  // someone else removed it on the server just now
  for (auto& [who, files] : owned_) files.erase(name);
  return std::string(kFolder) + "/" + name;
}

void Uploads::handle(const httplib::Request& req, httplib::Response& res,
                     const httplib::ContentReader& reader, const std::string& owner) {
  // Every refusal still reads the body (as httplib does for bodies over its limit), so the
  // connection stays usable for the client's next request.
  std::optional<UserError> error;
  const auto refuse = [&](UserError e) {
    if (!error) error = std::move(e);
  };
  const bool multipart = req.is_multipart_form_data();
  auto drain_and_throw = [&]() {
    // httplib parses a multipart body with the two-callback form only.
    const auto skip = [](const char*, std::size_t) { return true; };
    if (multipart)
      reader([](const httplib::MultipartFormData&) { return true; }, skip);
    else
      reader(skip);
    throw *error;
  };
  for (const auto& [key, value] : req.params)
    if (key != "name")
      refuse(UserError("bad_query", key, key + ": unknown query parameter (only name)"));
    else if (req.get_param_value_count("name") > 1)
      refuse(UserError("bad_query", "name", "name: given more than once"));
  if (root_.empty())
    refuse(UserError("forbidden", "--data-root",
                     "this server has no data folder to store uploads in (start it with "
                     "--data-root)"));
  if (quota_ == 0)
    refuse(UserError("forbidden", "--upload-quota", "uploads are turned off on this server"));
  std::string name = req.get_param_value("name");
  if (!multipart && name.empty())
    refuse(field_error("name", "give the file's name: POST /api/v1/volumes?name=cell.tif"));
  if (!name.empty() && !error) {
    try {
      name = clean_name(name, "name");
    } catch (const UserError& e) {
      refuse(e);
    }
  }
  // The folder's refusal (a symlinked uploads/ that leads out) is a refusal like the others: the
  // body is read before the answer.
  fs::path dir;
  if (!error) try {
      dir = folder();
    } catch (const UserError& e) {
      refuse(e);
    }
  const auto length = req.get_header_value<std::uint64_t>("Content-Length");
  if (error) drain_and_throw();

  std::uint64_t id = 0;
  std::size_t room = 0;  // bytes this upload may take
  // The quota that binds: the server's, or this uploader's own (--upload-quota-per-token).
  const auto space = [&] {
    const bool own = owner_quota_ > 0 && owner_quota_ < quota_;
    return mib(room) + " of " + mib(own ? owner_quota_ : quota_) +
           (own ? " per token (--upload-quota-per-token)" : "");
  };
  {
    const std::lock_guard lock(mutex_);
    room = room_locked(owner);
    if (length > room)
      refuse(UserError("too_large", "file",
                       "this file (" + mib(length) + ") does not fit in the upload space left (" +
                           space() + ")"));
    id = next_id_++;
    reserved_[id] = {owner, 0};
  }
  // Releases the reservation and removes the temporary file, whatever happens.
  const fs::path temp = dir / (kPartial + std::to_string(::getpid()) + "-" + std::to_string(id));
  struct Cleanup {
    Uploads& u;
    std::uint64_t id;
    const fs::path& temp;
    ~Cleanup() {
      const std::lock_guard lock(u.mutex_);
      u.reserved_.erase(id);
      std::error_code ec;
      fs::remove(temp, ec);
    }
  } cleanup{*this, id, temp};
  if (error) drain_and_throw();

  std::ofstream out(temp, std::ios::binary | std::ios::trunc);
  // The server's own folders stay out of answers: named from the data root.
  const std::string temp_name = std::string(kFolder) + "/" + temp.filename().string();
  if (!out) throw std::runtime_error("cannot write " + temp_name);
  std::size_t written = 0;
  bool in_file = !multipart, file_seen = !multipart;
  const auto sink = [&](const char* data, std::size_t n) {
    if (!in_file || error) return true;
    written += n;
    {
      const std::lock_guard lock(mutex_);
      reserved_[id].bytes = written;
      if (written > room)
        refuse(UserError("too_large", "file",
                         "this file does not fit in the upload space left (" + space() + ")"));
    }
    out.write(data, static_cast<std::streamsize>(n));
    return true;
  };
  bool read = false;
  if (multipart) {
    read = reader(
        [&](const httplib::MultipartFormData& part) {
          in_file = !part.filename.empty() && !file_seen;
          if (!part.filename.empty() && file_seen)
            refuse(field_error("file", "send one file per upload"));
          if (in_file) {
            file_seen = true;
            if (name.empty()) {
              try {
                name = clean_name(part.filename, "file");
              } catch (const UserError& e) {
                refuse(e);
              }
            }
          }
          return true;
        },
        sink);
  } else {
    read = reader(sink);
  }
  if (error) throw *error;
  if (!read) {
    if (res.status == 413)
      throw UserError("too_large", "file",
                      "this file is larger than the server's upload quota (" + mib(quota_) + ")");
    throw UserError("bad_request", "body", "the upload was cut off or is not valid multipart");
  }
  if (!file_seen) throw field_error("file", "the form has no file part");
  out.close();
  if (!out) throw std::runtime_error("cannot write " + temp_name + " (disk full?)");
  if (written == 0) throw field_error("file", "the file is empty");

  std::string stored;
  {
    const std::lock_guard lock(mutex_);
    if (finished_bytes(dir) + written > quota_)
      throw UserError("too_large", "file", "this file does not fit in the upload space left");
    stored = free_name(name, [&](const std::string& n) { return fs::exists(dir / n); });
    fs::rename(temp, dir / stored);
    for (auto& [who, files] : owned_) files.erase(stored);  // a free name: any entry is stale
    owned_[owner][stored] = written;
  }
  const std::string volume = std::string(kFolder) + "/" + stored;
  nlohmann::json entry;
  try {
    entry = validate_(volume);
  } catch (const UserError& e) {
    std::error_code ec;
    fs::remove(dir / stored, ec);
    {
      const std::lock_guard lock(mutex_);
      owned_[owner].erase(stored);
    }
    throw UserError(e.code(), "file", without_field(e.what()));
  }
  res.status = 201;
  res.set_content(entry.dump(), "application/json");
}

}  // namespace ivie::upload
