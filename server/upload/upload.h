// Volume uploads (POST /api/v1/volumes): a raw body named by ?name= or one multipart file part,
// streamed into <data root>/uploads/ within a per-server quota (and one per uploader's token),
// then loaded once to validate; DELETE /api/v1/volumes/uploads/NAME removes one again.
// Depends on: cpp-httplib, nlohmann-json, renderer/core (errors).
#pragma once
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

namespace httplib {
struct Request;
struct Response;
class ContentReader;
}  // namespace httplib

namespace ivie::upload {

// The folder (below the data root) that uploads go to; listed like every other folder.
inline constexpr const char* kFolder = "uploads";

// Checks a just stored volume ("uploads/NAME") the way every volume is checked, by loading it;
// returns its listing entry or throws the loader's UserError.
using Validate = std::function<nlohmann::json(const std::string& name)>;

// The name an upload is stored under: the last component of `raw` (browsers may send a full
// path), which must be valid UTF-8 without control characters (bidirectional controls
// included), not start with '.', start or end with a space or be a Windows device name
// (CON.tif), and be at most 200 bytes. UserError "invalid_field" naming `field` otherwise.
std::string clean_name(const std::string& raw, const std::string& field);

// `name`, or "stem-2.ext", "stem-3.ext", ... (the extension is everything from the first '.',
// so "a.ome.tif" becomes "a-2.ome.tif"): the first that `taken` says is free.
std::string free_name(const std::string& name,
                      const std::function<bool(const std::string&)>& taken);

class Uploads {
 public:
  // `data_root` empty or `quota` 0: every upload is refused (403) with the reason.
  // `owner_quota` (0: none): bytes each uploader (an auth identity) may hold in the folder, counted
  // over the files it uploaded while this server runs.
  Uploads(std::filesystem::path data_root, std::size_t quota, Validate validate,
          std::size_t owner_quota = 0);

  // The POST handler: 201 with the volume's listing entry; UserError for the client's mistakes
  // (bad name 400, over a quota 413, unreadable file 400 with the loader's message). `owner`
  // names the uploader for the per-owner quota.
  void handle(const httplib::Request& req, httplib::Response& res,
              const httplib::ContentReader& reader, const std::string& owner = "");
  // The DELETE handler's work: removes the upload `name` (exactly a name clean_name() keeps as
  // it is: no path) and frees its bytes of the folder's and its uploader's quota; returns its
  // volume name ("uploads/NAME"). UserError on field "name": not a plain name 400, a link 403
  // (never followed), nothing of that name 404; uploads turned off 403 as for handle().
  std::string remove(const std::string& name);
  // Bytes the upload folder holds now plus those reserved by uploads in progress.
  std::size_t used() const;
  // Bytes of `owner`'s uploads still in the folder plus its uploads in progress.
  std::size_t used_by(const std::string& owner) const;
  std::size_t quota() const { return quota_; }
  std::size_t owner_quota() const { return owner_quota_; }

 private:
  std::filesystem::path folder() const;  // creates it; refuses one that leads out of the root
  std::size_t used_locked() const;
  std::size_t used_by_locked(const std::string& owner) const;
  // The bytes `owner` may still add: the least of the folder's and its own space left.
  std::size_t room_locked(const std::string& owner) const;

  struct Reservation {
    std::string owner;
    std::size_t bytes = 0;  // written so far
  };
  std::filesystem::path root_;
  std::size_t quota_;
  Validate validate_;
  std::size_t owner_quota_;
  mutable std::mutex mutex_;  // guards reserved_, owned_ and the choice of final names
  std::map<std::uint64_t, Reservation> reserved_;  // per upload in progress
  // owner -> stored file name -> its size (files deleted since no longer count).
  std::map<std::string, std::map<std::string, std::size_t>> owned_;
  std::uint64_t next_id_ = 0;
};

}  // namespace ivie::upload
