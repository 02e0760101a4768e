// NRRD loader: attached or detached header, raw or gzip encoding, 3-D or 4-D with a leading
// channel axis; and its plane reader (the data streamed front to back). Depends on: detail.h (byte
// streams, checks, conversions).
#include <algorithm>
#include <bit>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include "renderer/core/errors.h"
#include "renderer/core/text.h"
#include "renderer/volume/detail.h"

namespace ivie::volume {
namespace {

// Everything the loader needs from a header.
struct NrrdHeader {
  VolumeInfo info;
  FileType type = FileType::uint8;
  std::string data_path;  // the header's own file when attached
  std::size_t data_offset = 0;
  std::int64_t byte_skip = 0;  // -1: the data is the last bytes of the file (raw only)
  std::int64_t line_skip = 0;
  bool gzip = false;
  bool big_endian = false;
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

std::vector<std::string> words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

FileType parse_type(const std::string& path, const std::string& t) {
  static const std::map<std::string, FileType> types = {
      {"uchar", FileType::uint8},           {"unsigned char", FileType::uint8},
      {"uint8", FileType::uint8},           {"uint8_t", FileType::uint8},
      {"signed char", FileType::int8},      {"int8", FileType::int8},
      {"int8_t", FileType::int8},           {"ushort", FileType::uint16},
      {"unsigned short", FileType::uint16}, {"unsigned short int", FileType::uint16},
      {"uint16", FileType::uint16},         {"uint16_t", FileType::uint16},
      {"short", FileType::int16},           {"short int", FileType::int16},
      {"signed short", FileType::int16},    {"signed short int", FileType::int16},
      {"int16", FileType::int16},           {"int16_t", FileType::int16},
      {"float", FileType::float32},
  };
  const auto it = types.find(t);
  if (it == types.end())
    throw file_error(path, "type: '" + printable(t) +
                               "' is not supported (uint8, int8, uint16, int16 and float are)");
  return it->second;
}

// "(1,0,0)" -> its length; "none" -> 0.
double direction_length(const std::string& path, const std::string& v) {
  if (v == "none") return 0.0;
  if (v.size() < 2 || v.front() != '(' || v.back() != ')')
    throw file_error(path, "space directions: '" + printable(v) + "' is not a vector like (1,0,0)");
  std::string inner = v.substr(1, v.size() - 2);
  std::replace(inner.begin(), inner.end(), ',', ' ');
  double sum = 0;
  int nonzero = 0;
  for (const auto& c : words(inner)) {
    const double x = parse_number(path, "space directions", c);
    sum += x * x;
    nonzero += x != 0.0;
  }
  if (nonzero > 1) return -std::sqrt(sum);  // negative flags a rotated axis for a note
  return std::sqrt(sum);
}

NrrdHeader read_header(const std::string& path) {
  // A header is small: it is read from the first 1 MiB at most, so a file without line breaks
  // costs no more than that.
  constexpr std::size_t kMaxHeader = 1u << 20;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw file_error(path, "cannot open the file");
  std::string text;
  // In pieces that double from 4 KiB until the blank line that ends an attached header, so a
  // small file costs a small buffer.
  while (text.size() < kMaxHeader && in && text.find("\n\n") == std::string::npos &&
         text.find("\n\r\n") == std::string::npos) {
    const std::size_t old = text.size();
    text.resize(std::min(kMaxHeader, old + std::max<std::size_t>(old, 4096)));
    in.read(text.data() + old, static_cast<std::streamsize>(text.size() - old));
    text.resize(old + static_cast<std::size_t>(in.gcount()));
  }
  const bool whole_file = !in;  // the reads above stopped at the end of the file
  std::size_t at = 0;           // where the next line starts
  auto next_line = [&](std::string& line) {
    if (at >= text.size()) return false;
    auto end = text.find('\n', at);
    if (end == std::string::npos) {
      if (!whole_file)
        throw file_error(path, "the header does not end within its first 1 MiB: not a NRRD file");
      end = text.size();  // a detached header's last line may lack its line break
    }
    line = text.substr(at, end - at);
    at = std::min(end + 1, text.size());
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };
  std::string line;
  if (!next_line(line) || !line.starts_with("NRRD000"))
    throw file_error(path, "wrong magic bytes for a NRRD file (expected NRRD000x)");

  std::map<std::string, std::string> fields;
  bool ended_by_blank = false;
  while (next_line(line)) {
    if (line.empty()) {
      ended_by_blank = true;
      break;
    }
    if (line[0] == '#') continue;
    const auto colon = line.find(": ");
    if (colon == std::string::npos) {
      if (line.find(":=") != std::string::npos) continue;  // key/value pairs: not needed
      throw file_error(path, "header line '" + printable(line) + "' is not 'field: value'");
    }
    fields[line.substr(0, colon)] = trim(line.substr(colon + 2));
  }
  auto get = [&](const std::string& key) -> const std::string* {
    const auto it = fields.find(key);
    return it == fields.end() ? nullptr : &it->second;
  };
  auto need = [&](const std::string& key) -> const std::string& {
    const auto* v = get(key);
    if (!v) throw file_error(path, "the header has no '" + key + "' field");
    return *v;
  };

  NrrdHeader h;
  h.type = parse_type(path, need("type"));
  const auto dimension = parse_integer(path, "dimension", need("dimension"));
  if (dimension < 3 || dimension > 5)
    throw file_error(path, "dimension: " + std::to_string(dimension) +
                               " is not supported (3; 4 with a leading channel axis or a trailing "
                               "time axis, kinds '... time'; 5: channels, x, y, z, time)");
  const auto size_words = words(need("sizes"));
  if (static_cast<std::int64_t>(size_words.size()) != dimension)
    throw file_error(path, "sizes: " + std::to_string(size_words.size()) +
                               " numbers for dimension " + std::to_string(dimension));
  std::vector<std::int64_t> sizes;
  for (const auto& w : size_words) sizes.push_back(parse_integer(path, "sizes", w));
  // A trailing time axis: 4-D x y z t (its kind "time") or 5-D c x y z t. Time is the slowest
  // axis, so each time point's samples lie together.
  const auto kinds = get("kinds") ? words(*get("kinds")) : std::vector<std::string>{};
  const bool timed = dimension == 5 || (dimension == 4 && kinds.size() == 4 && kinds[3] == "time");
  const bool channelled = dimension - (timed ? 1 : 0) == 4;
  const std::size_t first = channelled ? 1 : 0;  // the first spatial axis
  const std::int64_t channels = channelled ? sizes[0] : 1;
  if (channels < 1 || channels > 1024)
    throw file_error(path, "sizes: a channel axis of " + std::to_string(channels) +
                               " is not a channel count (1 to 1024)");
  const std::int64_t times = timed ? sizes.back() : 1;
  if (times < 1 || times > (1 << 20))
    throw file_error(path, "sizes: a time axis of " + std::to_string(times) +
                               " is not a time point count (1 to 1048576)");
  const Dims dims{sizes[first], sizes[first + 1], sizes[first + 2]};

  Spacing spacing{1, 1, 1};
  std::vector<std::string> notes;
  if (const auto* s = get("spacings")) {
    const auto w = words(*s);
    if (static_cast<std::int64_t>(w.size()) != dimension)
      throw file_error(path, "spacings: " + std::to_string(w.size()) + " numbers for dimension " +
                                 std::to_string(dimension));
    for (int a = 0; a < 3; ++a) spacing[a] = parse_number(path, "spacings", w[first + a]);
  } else if (const auto* d = get("space directions")) {
    const auto w = words(*d);
    if (static_cast<std::int64_t>(w.size()) != dimension)
      throw file_error(path, "space directions: " + std::to_string(w.size()) +
                                 " vectors for dimension " + std::to_string(dimension));
    for (int a = 0; a < 3; ++a) {
      const double len = direction_length(path, w[first + a]);
      if (len < 0)
        notes.push_back("space directions are not axis-aligned: only their lengths are used");
      spacing[a] = std::abs(len);
    }
  } else {
    notes.push_back("spacing not stored: 1 1 1 assumed");
  }
  for (int a = 0; a < 3; ++a)
    if (!(spacing[a] > 0))
      throw file_error(path, "spacing of axis " + std::string(1, "xyz"[a]) + " is " +
                                 std::to_string(spacing[a]) + ": must be positive");

  std::string unit;
  if (const auto* u = get("space units")) {
    const auto q = u->find('"');
    const auto e = q == std::string::npos ? q : u->find('"', q + 1);
    if (e != std::string::npos) unit = normalize_unit(u->substr(q + 1, e - q - 1));
  }

  h.info = make_info(path, "nrrd", dims, static_cast<int>(channels), h.type, spacing, unit);
  h.info.notes.insert(h.info.notes.end(), notes.begin(), notes.end());
  h.info.times = static_cast<int>(times);
  if (times > 1)
    h.info.notes.push_back(std::to_string(times) +
                           " time points: volume.time picks one (the first by default)");

  const std::string& encoding = need("encoding");
  if (encoding == "gzip" || encoding == "gz") {
    h.gzip = true;
  } else if (encoding != "raw") {
    throw file_error(path,
                     "encoding: '" + printable(encoding) + "' is not supported (raw and gzip are)");
  }
  if (file_type_size(h.type) > 1) {
    const std::string& endian = need("endian");
    if (endian != "little" && endian != "big")
      throw file_error(path, "endian: '" + printable(endian) + "' is neither little nor big");
    h.big_endian = endian == "big";
  }
  if (const auto* s = get("byte skip")) h.byte_skip = parse_integer(path, "byte skip", *s);
  if (const auto* s = get("line skip")) h.line_skip = parse_integer(path, "line skip", *s);
  if (h.byte_skip < -1 || h.line_skip < 0 || (h.byte_skip == -1 && h.gzip))
    throw file_error(path,
                     "byte skip / line skip: negative values other than 'byte skip: -1' "
                     "for raw data are not valid");

  const std::string* data = get("data file");
  if (!data) data = get("datafile");
  if (data) {
    if (data->starts_with("LIST") || words(*data).size() > 1)
      throw file_error(path, "data file: lists of data files are not supported");
    if (data->find('\0') != std::string::npos)
      throw file_error(path, "data file: '" + printable(*data) + "' contains a NUL byte");
    // The name goes into messages and listings (JSON): found by fuzz_nrrd.
    if (!valid_utf8(*data))
      throw file_error(path, "data file: '" + printable(*data) + "' is not valid UTF-8");
    const std::filesystem::path p(*data);
    h.data_path =
        p.is_absolute() ? p.string() : (std::filesystem::path(path).parent_path() / p).string();
    h.info.data_files.push_back(h.data_path);
  } else {
    if (!ended_by_blank)
      throw file_error(path,
                       "the header has neither a blank line before the data nor a 'data file'");
    h.data_path = path;
    h.data_offset = at;
  }
  return h;
}

// Where the samples start in the data file, after `line skip` lines and `byte skip` bytes.
std::size_t data_start(const NrrdHeader& h, std::size_t sample_bytes) {
  std::size_t start = h.data_offset;
  if (h.line_skip > 0) {
    file_size_of(h.data_path);  // refuses what is not a regular file before reading it
    std::ifstream in(h.data_path, std::ios::binary);
    in.seekg(static_cast<std::streamoff>(start));
    // ignore(), not getline(): a "line" of a binary file may be the whole file.
    for (std::int64_t i = 0; i < h.line_skip; ++i)
      if (!in.ignore(std::numeric_limits<std::streamsize>::max(), '\n') || in.eof())
        throw file_error(h.data_path, "line skip: the file has fewer than " +
                                          std::to_string(h.line_skip) + " lines");
    start = static_cast<std::size_t>(in.tellg());
  }
  if (h.byte_skip == -1) {
    const std::size_t size = file_size_of(h.data_path);
    if (size < sample_bytes)
      throw file_error(h.data_path, "truncated: " + std::to_string(sample_bytes) +
                                        " sample bytes expected, the file has " +
                                        std::to_string(size));
    return size - sample_bytes;
  }
  return start + static_cast<std::size_t>(h.byte_skip);
}

// Where the samples start in the data file, once it is known to hold all time points of `one`
// bytes each (`path`: the header's file, for messages). Checked before anything is allocated: a
// short file must not cost a full-size buffer. Deflate inflates at most 1032:1 (zlib's documented
// limit, headers not counted), so a gzip stream too short for the declared size is refused here
// too, before anything is inflated.
std::size_t checked_data_start(const std::string& path, const NrrdHeader& h, std::size_t one) {
  std::size_t bytes = 0;
  if (__builtin_mul_overflow(one, static_cast<std::size_t>(h.info.times), &bytes))
    throw file_error(path, "sizes: the samples of all time points overflow 64 bits");
  const std::size_t start = data_start(h, bytes);
  constexpr std::size_t kMaxDeflateRatio = 1032;
  const std::size_t size = file_size_of(h.data_path);
  const std::size_t have = size > start ? size - start : 0;
  if (!h.gzip && have < bytes)
    throw file_error(h.data_path, "truncated: " + std::to_string(bytes) +
                                      " sample bytes expected after byte " + std::to_string(start) +
                                      ", the file has " + std::to_string(have));
  if (h.gzip && have < bytes / kMaxDeflateRatio)
    throw file_error(h.data_path, "truncated: the header declares " + std::to_string(bytes) +
                                      " sample bytes, more than the " + std::to_string(have) +
                                      " gzip bytes after byte " + std::to_string(start) +
                                      " can inflate to");
  return start;
}

// The planes of every time point read from the data in the file's order (a gzip stream once,
// front to back); the channels of a plane are interleaved there, voxel by voxel.
class NrrdPlanes final : public PlaneReader {
 public:
  explicit NrrdPlanes(const std::string& path) : h_(read_header(path)) {
    info_ = h_.info;
    type_ = h_.type;
    const std::size_t one =
        checked_bytes(path, h_.info.dims, h_.info.channels, file_type_size(h_.type));
    const std::size_t start = checked_data_start(path, h_, one);
    source_ = h_.gzip ? open_gzip(h_.data_path, start) : open_plain(h_.data_path, start);
    swap_ = h_.big_endian != (std::endian::native == std::endian::big);
  }

  void read_plane(int t, std::int64_t z, std::span<const std::span<std::byte>> out) override {
    const std::int64_t plane = static_cast<std::int64_t>(t) * info_.dims[2] + z;
    if (plane != next_)
      throw std::logic_error("volume::NrrdPlanes::read_plane(): planes out of order");
    read_samples(*source_, out, file_type_size(type_), true, swap_);
    // Only a stream read to its end can say it holds more than the header declares.
    if (++next_ == info_.dims[2] * info_.times) source_->finish();
  }

 private:
  NrrdHeader h_;
  std::unique_ptr<ByteSource> source_;
  bool swap_ = false;
  std::int64_t next_ = 0;  // the plane the stream stands at, counted over time points
};

}  // namespace

VolumeInfo probe_nrrd(const std::string& path) { return read_header(path).info; }

Volume load_nrrd(const std::string& path, const LoadOptions& options) {
  NrrdHeader h = read_header(path);
  // One time point's bytes (what is loaded).
  const std::size_t one = checked_bytes(path, h.info.dims, h.info.channels, file_type_size(h.type));
  check_budget(path, one, options);
  const std::size_t start = checked_data_start(path, h, one);
  auto fields = allocate_channels(path, h.info, h.type, options);
  // The time points before the one loaded: skipped in the file, or inflated and dropped.
  const std::size_t before = one * static_cast<std::size_t>(options.time);
  auto source = h.gzip ? open_gzip(h.data_path, start) : open_plain(h.data_path, start + before);
  if (h.gzip) {
    std::vector<std::byte> scratch(std::min<std::size_t>(before, std::size_t{1} << 20));
    for (std::size_t left = before; left > 0; left -= std::min(left, scratch.size()))
      source->read(std::span(scratch).first(std::min(left, scratch.size())));
  }
  const bool swap = h.big_endian != (std::endian::native == std::endian::big);
  read_channels(*source, fields, true, swap);
  // Only a stream read to its end can say it holds more than the header declares.
  if (options.time + 1 == h.info.times) source->finish();
  return finish_volume(path, std::move(fields), h.type, std::move(h.info), options);
}

std::unique_ptr<PlaneReader> open_nrrd_planes(const std::string& path) {
  return std::make_unique<NrrdPlanes>(path);
}

}  // namespace ivie::volume
