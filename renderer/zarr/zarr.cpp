// The OME-Zarr reader: NGFF multiscales metadata (v0.4 on Zarr v2, v0.5 on Zarr v3), array
// metadata, chunk keys, the sharding index, and box reads that decode only the chunks touched.
// Depends on: zarr.h, codecs.h, renderer/core/errors.h; nlohmann_json.
#include "renderer/zarr/zarr.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>

#include "renderer/core/errors.h"
#include "renderer/core/text.h"
#include "renderer/zarr/codecs.h"

namespace ivie::zarr {

namespace fs = std::filesystem;
using nlohmann::json;

std::size_t dtype_size(DType t) {
  switch (t) {
    case DType::uint8:
    case DType::int8:
      return 1;
    case DType::uint16:
    case DType::int16:
      return 2;
    case DType::float32:
      return 4;
  }
  return 1;
}

const char* to_string(DType t) {
  switch (t) {
    case DType::uint8:
      return "uint8";
    case DType::int8:
      return "int8";
    case DType::uint16:
      return "uint16";
    case DType::int16:
      return "int16";
    case DType::float32:
      return "float32";
  }
  return "?";
}

Region full_region(const Level& level) { return {{0, 0, 0}, level.dims}; }

namespace detail {

// Limits that keep a hostile store from allocating what its metadata claims: one decoded chunk
// (or inner chunk), the entries of one shard index, a metadata file, the dimensions of an array.
constexpr std::size_t kMaxChunkBytes = std::size_t{1} << 30;
constexpr std::int64_t kMaxShardChunks = std::int64_t{1} << 22;
constexpr std::size_t kMaxMetadataBytes = std::size_t{16} << 20;
constexpr std::int64_t kMaxDim = std::int64_t{1} << 40;
constexpr std::int64_t kMaxChunksPerRead = std::int64_t{1} << 20;

// The bytes->bytes steps of a chunk's decoding, in decode order.
struct Step {
  bool crc = false;  // a crc32c checksum to check and strip; else a decompressor
  Compressor compressor = Compressor::none;
};

// How an encoded chunk becomes samples: the byte steps, the byte order, a transpose.
struct Pipeline {
  std::vector<Step> steps;
  bool big_endian = false;
  std::vector<int> order;  // transpose: encoded axis i is decoded axis order[i]; empty: none
};

struct Array {
  std::string dir;   // the array's folder
  std::string meta;  // its metadata file, for messages
  int nd = 0;
  std::vector<std::int64_t> shape;
  std::vector<std::int64_t> chunk;  // the decoded unit (a shard's inner chunk when sharded)
  std::vector<std::int64_t> shard;  // the file unit: the shard, or the chunk itself
  DType type = DType::uint8;
  std::vector<std::byte> fill;  // one sample, native byte order
  bool default_keys = false;    // Zarr v3 "default" keys: "c" first
  char separator = '.';
  Pipeline pipeline;
  bool sharded = false;
  bool index_at_end = true;
  Pipeline index;
  // Which array dimension is t, c, z, y, x (-1: absent).
  int dim_t = -1, dim_c = -1, dim_z = -1, dim_y = -1, dim_x = -1;
  std::string root;  // the store's canonical folder: every file read must lie inside it
};

namespace {

std::string read_text(const std::string& file) {
  std::error_code ec;
  const auto size = fs::file_size(file, ec);
  if (ec) throw file_error(file, "cannot read the metadata file: " + ec.message());
  if (size > kMaxMetadataBytes)
    throw file_error(file, "metadata file of " + std::to_string(size) + " bytes (at most " +
                               std::to_string(kMaxMetadataBytes) + " are read)");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw file_error(file, "cannot open the metadata file");
  std::string text(static_cast<std::size_t>(size), '\0');
  in.read(text.data(), static_cast<std::streamsize>(size));
  if (static_cast<std::size_t>(in.gcount()) != size) throw file_error(file, "truncated metadata");
  return text;
}

// A parser's message fit for JSON: it may quote the bytes it stopped at, which need not be UTF-8.
std::string utf8_message(std::string_view text) {
  if (valid_utf8(text)) return std::string(text);
  std::string out;
  static const char* hex = "0123456789ABCDEF";
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x80) {
      out += ch;
    } else {
      out += {'\\', 'x', hex[c >> 4], hex[c & 15]};
    }
  }
  return out;
}

json read_json(const std::string& file) {
  const std::string text = read_text(file);
  try {
    json j = json::parse(text);
    if (!j.is_object()) throw file_error(file, "metadata is not a JSON object");
    return j;
  } catch (const json::exception& e) {
    throw file_error(file, "bad JSON: " + utf8_message(e.what()));
  }
}

bool inside(const fs::path& root, const fs::path& p) {
  auto [r, q] = std::mismatch(root.begin(), root.end(), p.begin(), p.end());
  return r == root.end();
}

// A file the store reads must lie inside it once symlinks are followed.
void check_inside(const std::string& root, const std::string& file) {
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(file, ec);
  if (ec || !inside(fs::path(root), p))
    throw UserError("forbidden", file, file + ": leads outside the store (a symlink or '..')");
}

// A dataset path from the metadata: relative, '/'-separated, no '.', '..' or empty components.
std::string checked_relative(const std::string& meta, const std::string& path) {
  if (path.empty() || path.front() == '/' || path.find('\\') != std::string::npos ||
      path.find('\0') != std::string::npos)
    throw file_error(meta, "dataset path '" + path + "' is not a relative path inside the store");
  std::size_t start = 0;
  while (start <= path.size()) {
    const auto end = std::min(path.find('/', start), path.size());
    const std::string part = path.substr(start, end - start);
    if (part.empty() || part == "." || part == "..")
      throw file_error(meta, "dataset path '" + path + "' leaves the store or names no folder");
    start = end + 1;
  }
  return path;
}

std::int64_t checked_dim(const std::string& meta, const json& v, const char* what) {
  if (!v.is_number_integer()) throw file_error(meta, std::string(what) + " is not an integer");
  const auto n = v.get<std::int64_t>();
  if (n < 1 || n > kMaxDim)
    throw file_error(meta, std::string(what) + " " + std::to_string(n) + " is out of range (1 to " +
                               std::to_string(kMaxDim) + ")");
  return n;
}

std::vector<std::int64_t> dims_of(const std::string& meta, const json& v, const char* what) {
  if (!v.is_array() || v.empty() || v.size() > 5)
    throw file_error(meta, std::string(what) + " must list 1 to 5 dimensions");
  std::vector<std::int64_t> out;
  for (const auto& d : v) out.push_back(checked_dim(meta, d, what));
  return out;
}

std::size_t product_bytes(const std::string& meta, const std::vector<std::int64_t>& dims,
                          std::size_t width, const char* what) {
  std::size_t n = width;
  for (auto d : dims)
    if (__builtin_mul_overflow(n, static_cast<std::size_t>(d), &n) || n > kMaxChunkBytes)
      throw file_error(meta, std::string(what) + " holds more than " +
                                 std::to_string(kMaxChunkBytes) + " bytes (a chunk bomb?)");
  return n;
}

// Zarr v2 dtypes: "<u2", ">i2", "|u1", "<f4", ...
DType parse_v2_dtype(const std::string& meta, const std::string& s, bool& big) {
  if (s.size() != 3) throw file_error(meta, "unsupported dtype '" + s + "'");
  big = s[0] == '>';
  const std::string t = s.substr(1);
  if (t == "u1") return DType::uint8;
  if (t == "i1") return DType::int8;
  if (t == "u2") return DType::uint16;
  if (t == "i2") return DType::int16;
  if (t == "f4") return DType::float32;
  throw file_error(meta, "unsupported dtype '" + s + "' (read: u1, i1, u2, i2, f4)");
}

DType parse_v3_dtype(const std::string& meta, const std::string& s) {
  if (s == "uint8") return DType::uint8;
  if (s == "int8") return DType::int8;
  if (s == "uint16") return DType::uint16;
  if (s == "int16") return DType::int16;
  if (s == "float32") return DType::float32;
  throw file_error(meta,
                   "unsupported data_type '" + s + "' (read: uint8, int8, uint16, int16, float32)");
}

template <class T>
std::vector<std::byte> bytes_of(T v) {
  std::vector<std::byte> out(sizeof(T));
  std::memcpy(out.data(), &v, sizeof(T));
  return out;
}

std::vector<std::byte> parse_fill(const std::string& meta, const json& v, DType t) {
  double d = 0;
  if (v.is_null()) {
    d = 0;  // v2: no fill value; such chunks are never missing in a complete store
  } else if (v.is_number()) {
    d = v.get<double>();
  } else if (v.is_string()) {
    const auto s = v.get<std::string>();
    if (s == "NaN") {
      d = std::numeric_limits<double>::quiet_NaN();
    } else if (s == "Infinity") {
      d = std::numeric_limits<double>::infinity();
    } else if (s == "-Infinity") {
      d = -std::numeric_limits<double>::infinity();
    } else if (s.size() == 10 && s.starts_with("0x") && t == DType::float32 &&
               s.find_first_not_of("0123456789abcdefABCDEF", 2) == std::string::npos) {
      const auto bits = static_cast<std::uint32_t>(std::stoul(s.substr(2), nullptr, 16));
      return bytes_of(std::bit_cast<float>(bits));
    } else {
      throw file_error(meta, "fill_value '" + s + "' is not a number");
    }
  } else {
    throw file_error(meta, "fill_value is neither a number nor null");
  }
  auto integer = [&](double lo, double hi) {
    if (!(d >= lo && d <= hi) || std::floor(d) != d)
      throw file_error(meta,
                       "fill_value " + v.dump() + " does not fit the " + to_string(t) + " samples");
    return d;
  };
  switch (t) {
    case DType::uint8:
      return bytes_of(static_cast<std::uint8_t>(integer(0, 255)));
    case DType::int8:
      return bytes_of(static_cast<std::int8_t>(integer(-128, 127)));
    case DType::uint16:
      return bytes_of(static_cast<std::uint16_t>(integer(0, 65535)));
    case DType::int16:
      return bytes_of(static_cast<std::int16_t>(integer(-32768, 32767)));
    case DType::float32:
      return bytes_of(static_cast<float>(d));
  }
  return {};
}

Compressor compressor_named(const std::string& meta, const std::string& id) {
  if (id == "blosc") return Compressor::blosc;
  if (id == "zstd") return Compressor::zstd;
  if (id == "zlib") return Compressor::zlib;
  if (id == "gzip") return Compressor::gzip;
  throw file_error(
      meta, "unsupported compressor/codec '" + id + "' (read: blosc, zstd, zlib, gzip, none)");
}

bool parse_endian(const std::string& meta, const json& codec) {
  if (!codec.contains("configuration") || !codec["configuration"].contains("endian")) return false;
  const auto e = codec["configuration"]["endian"].get<std::string>();
  if (e != "little" && e != "big") throw file_error(meta, "bytes codec endian '" + e + "'");
  return e == "big";
}

struct V3Codecs {
  Pipeline pipeline;
  const json* sharding = nullptr;  // the sharding_indexed codec's configuration, if any
};

// A Zarr v3 codec list: array->array codecs (transpose), one array->bytes codec (bytes or
// sharding_indexed), then bytes->bytes codecs; `nd` for the transpose's order.
V3Codecs parse_v3_codecs(const std::string& meta, const json& codecs, int nd, bool allow_shard) {
  if (!codecs.is_array() || codecs.empty()) throw file_error(meta, "codecs must be a list");
  V3Codecs out;
  bool have_bytes = false;
  for (const auto& c : codecs) {
    const auto name = c.at("name").get<std::string>();
    if (name == "transpose") {
      if (have_bytes) throw file_error(meta, "transpose after the bytes codec");
      if (!out.pipeline.order.empty()) throw file_error(meta, "more than one transpose codec");
      const auto& order = c.at("configuration").at("order");
      if (!order.is_array() || static_cast<int>(order.size()) != nd)
        throw file_error(meta, "transpose order must list " + std::to_string(nd) + " axes");
      std::vector<bool> seen(static_cast<std::size_t>(nd), false);
      for (const auto& o : order) {
        const int i = o.get<int>();
        if (i < 0 || i >= nd || seen[static_cast<std::size_t>(i)])
          throw file_error(meta, "transpose order " + order.dump() + " is not a permutation");
        seen[static_cast<std::size_t>(i)] = true;
        out.pipeline.order.push_back(i);
      }
    } else if (name == "bytes" || name == "endian") {
      if (have_bytes) throw file_error(meta, "more than one array->bytes codec");
      have_bytes = true;
      out.pipeline.big_endian = parse_endian(meta, c);
    } else if (name == "sharding_indexed") {
      if (!allow_shard) throw file_error(meta, "nested sharding_indexed codecs are not read");
      if (have_bytes) throw file_error(meta, "more than one array->bytes codec");
      if (!out.pipeline.order.empty())
        throw file_error(meta, "a transpose before sharding_indexed is not read");
      have_bytes = true;
      out.sharding = &c.at("configuration");
    } else if (name == "crc32c") {
      if (!have_bytes) throw file_error(meta, "crc32c before the bytes codec");
      out.pipeline.steps.push_back({true, Compressor::none});
    } else if (name == "blosc" || name == "zstd" || name == "gzip") {
      if (!have_bytes) throw file_error(meta, name + " before the bytes codec");
      out.pipeline.steps.push_back({false, compressor_named(meta, name)});
    } else {
      throw file_error(meta, "unsupported codec '" + name +
                                 "' (read: bytes, transpose, blosc, zstd, gzip, crc32c, "
                                 "sharding_indexed)");
    }
  }
  if (!have_bytes) throw file_error(meta, "no bytes codec");
  if (out.sharding && !out.pipeline.steps.empty())
    throw file_error(meta, "byte codecs after sharding_indexed are not read");
  std::reverse(out.pipeline.steps.begin(), out.pipeline.steps.end());  // decode order
  return out;
}

Array parse_v2_array(const std::string& dir) {
  Array a;
  a.dir = dir;
  a.meta = dir + "/.zarray";
  const json j = read_json(a.meta);
  try {
    if (j.value("zarr_format", 0) != 2) throw file_error(a.meta, "zarr_format is not 2");
    a.shape = dims_of(a.meta, j.at("shape"), "shape");
    a.chunk = dims_of(a.meta, j.at("chunks"), "chunks");
    if (a.chunk.size() != a.shape.size())
      throw file_error(a.meta, "chunks and shape have different lengths");
    a.nd = static_cast<int>(a.shape.size());
    a.shard = a.chunk;
    bool big = false;
    a.type = parse_v2_dtype(a.meta, j.at("dtype").get<std::string>(), big);
    a.pipeline.big_endian = big;
    a.fill = parse_fill(a.meta, j.contains("fill_value") ? j["fill_value"] : json(), a.type);
    if (j.value("order", std::string("C")) != "C")
      throw file_error(a.meta,
                       "order '" + j["order"].get<std::string>() + "' is not read (only C order)");
    if (j.contains("filters") && !j["filters"].is_null() && !j["filters"].empty())
      throw file_error(a.meta, "filters are not read: " + j["filters"].dump());
    const auto sep = j.value("dimension_separator", std::string("."));
    if (sep != "." && sep != "/")
      throw file_error(a.meta, "dimension_separator '" + sep + "' is neither '.' nor '/'");
    a.separator = sep[0];
    if (j.contains("compressor") && !j["compressor"].is_null())
      a.pipeline.steps.push_back(
          {false, compressor_named(a.meta, j["compressor"].at("id").get<std::string>())});
  } catch (const json::exception& e) {
    throw file_error(a.meta, std::string("unexpected metadata: ") + e.what());
  }
  return a;
}

Array parse_v3_array(const std::string& dir, const json& j, const std::string& meta) {
  Array a;
  a.dir = dir;
  a.meta = meta;
  try {
    if (j.value("node_type", std::string()) != "array")
      throw file_error(meta, "node_type is not 'array'");
    a.shape = dims_of(meta, j.at("shape"), "shape");
    a.nd = static_cast<int>(a.shape.size());
    const auto& grid = j.at("chunk_grid");
    if (grid.at("name").get<std::string>() != "regular")
      throw file_error(meta, "chunk_grid '" + grid["name"].get<std::string>() + "' is not read");
    a.shard = dims_of(meta, grid.at("configuration").at("chunk_shape"), "chunk_shape");
    if (a.shard.size() != a.shape.size())
      throw file_error(meta, "chunk_shape and shape have different lengths");
    a.type = parse_v3_dtype(meta, j.at("data_type").get<std::string>());
    a.fill = parse_fill(meta, j.at("fill_value"), a.type);
    a.default_keys = true;
    a.separator = '/';
    if (j.contains("chunk_key_encoding")) {
      const auto& k = j["chunk_key_encoding"];
      const auto name = k.at("name").get<std::string>();
      if (name != "default" && name != "v2")
        throw file_error(meta, "chunk_key_encoding '" + name + "' is not read");
      a.default_keys = name == "default";
      a.separator = a.default_keys ? '/' : '.';
      if (k.contains("configuration") && k["configuration"].contains("separator")) {
        const auto sep = k["configuration"]["separator"].get<std::string>();
        if (sep != "." && sep != "/")
          throw file_error(meta, "chunk key separator '" + sep + "' is neither '.' nor '/'");
        a.separator = sep[0];
      }
    }
    const auto codecs = parse_v3_codecs(meta, j.at("codecs"), a.nd, true);
    if (codecs.sharding) {
      const json& s = *codecs.sharding;
      a.sharded = true;
      a.chunk = dims_of(meta, s.at("chunk_shape"), "sharding chunk_shape");
      if (a.chunk.size() != a.shape.size())
        throw file_error(meta, "sharding chunk_shape and shape have different lengths");
      std::int64_t n = 1;
      for (int i = 0; i < a.nd; ++i) {
        const auto k = static_cast<std::size_t>(i);
        if (a.shard[k] % a.chunk[k] != 0)
          throw file_error(meta, "the shard shape is not a multiple of the inner chunk shape");
        n *= a.shard[k] / a.chunk[k];
        if (n > kMaxShardChunks)
          throw file_error(
              meta, "a shard holds more than " + std::to_string(kMaxShardChunks) + " inner chunks");
      }
      a.pipeline = parse_v3_codecs(meta, s.at("codecs"), a.nd, false).pipeline;
      a.index = parse_v3_codecs(meta, s.value("index_codecs", json::array({{{"name", "bytes"}}})),
                                a.nd, false)
                    .pipeline;
      for (const auto& step : a.index.steps)
        if (!step.crc)
          throw file_error(meta,
                           "a compressed shard index is not read (index codecs: bytes, "
                           "crc32c)");
      if (!a.index.order.empty()) throw file_error(meta, "a transposed shard index is not read");
      const auto where = s.value("index_location", std::string("end"));
      if (where != "end" && where != "start")
        throw file_error(meta, "index_location '" + where + "' is neither 'start' nor 'end'");
      a.index_at_end = where == "end";
    } else {
      a.chunk = a.shard;
      a.pipeline = codecs.pipeline;
    }
  } catch (const json::exception& e) {
    throw file_error(meta, std::string("unexpected metadata: ") + e.what());
  }
  return a;
}

struct Axis {
  std::string name, type, unit;
};

// The axes of a multiscale (v0.4 objects, v0.3 names) or, without any, those a plain array of
// `nd` dimensions is taken to have.
std::vector<Axis> parse_axes(const std::string& meta, const json& ms, int nd,
                             std::vector<std::string>& notes) {
  std::vector<Axis> axes;
  if (ms.contains("axes")) {
    for (const auto& a : ms["axes"]) {
      Axis x;
      if (a.is_string()) {
        x.name = a.get<std::string>();
      } else {
        x.name = a.at("name").get<std::string>();
        x.type = a.value("type", std::string());
        x.unit = a.value("unit", std::string());
      }
      if (x.type.empty()) x.type = x.name == "t" ? "time" : x.name == "c" ? "channel" : "space";
      axes.push_back(x);
    }
  } else {
    static const char* names[] = {"t", "c", "z", "y", "x"};
    if (nd < 2) throw file_error(meta, "an array of one dimension is not an image");
    for (int i = 5 - nd; i < 5; ++i)
      axes.push_back({names[i], i == 0 ? "time" : i == 1 ? "channel" : "space", ""});
    notes.push_back("axes not stored: taken to be the last " + std::to_string(nd) +
                    " of t, c, z, y, x");
  }
  if (static_cast<int>(axes.size()) != nd)
    throw file_error(meta, "the multiscale lists " + std::to_string(axes.size()) +
                               " axes, its arrays have " + std::to_string(nd) + " dimensions");
  return axes;
}

void assign_axes(const std::string& meta, const std::vector<Axis>& axes, Array& a) {
  std::vector<int> space;
  for (int i = 0; i < static_cast<int>(axes.size()); ++i) {
    const auto& ax = axes[static_cast<std::size_t>(i)];
    if (ax.type == "time") {
      if (a.dim_t >= 0) throw file_error(meta, "more than one time axis");
      a.dim_t = i;
    } else if (ax.type == "channel") {
      if (a.dim_c >= 0) throw file_error(meta, "more than one channel axis");
      a.dim_c = i;
    } else if (ax.type == "space") {
      space.push_back(i);
    } else {
      throw file_error(meta, "axis '" + ax.name + "' of type '" + ax.type + "' is not read");
    }
  }
  if (space.size() < 2 || space.size() > 3)
    throw file_error(
        meta, "an image needs 2 or 3 spatial axes, this one has " + std::to_string(space.size()));
  int* slots[3] = {&a.dim_z, &a.dim_y, &a.dim_x};
  const bool named = std::all_of(space.begin(), space.end(), [&](int i) {
    const auto& n = axes[static_cast<std::size_t>(i)].name;
    return n == "x" || n == "y" || n == "z";
  });
  for (std::size_t k = 0; k < space.size(); ++k) {
    const auto& n = axes[static_cast<std::size_t>(space[k])].name;
    int* slot = named ? (n == "z"   ? slots[0]
                         : n == "y" ? slots[1]
                                    : slots[2])
                      : slots[k + 3 - space.size()];
    if (*slot >= 0) throw file_error(meta, "spatial axis '" + n + "' appears twice");
    *slot = space[k];
  }
}

// The scale and translation one list of coordinateTransformations gives, per array dimension.
void apply_transforms(const std::string& meta, const json& list, int nd, std::vector<double>& scale,
                      std::vector<double>& shift) {
  if (!list.is_array()) throw file_error(meta, "coordinateTransformations is not a list");
  for (const auto& t : list) {
    const auto type = t.at("type").get<std::string>();
    if (type == "identity") continue;
    if (type != "scale" && type != "translation")
      throw file_error(meta, "coordinate transformation '" + type + "' is not read");
    if (t.contains("path"))
      throw file_error(meta, "coordinate transformations stored in a file are not read");
    const auto& v = t.at(type);
    if (!v.is_array() || static_cast<int>(v.size()) != nd)
      throw file_error(meta, type + " must list " + std::to_string(nd) + " numbers");
    for (int i = 0; i < nd; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double x = v[k].get<double>();
      if (!std::isfinite(x) || (type == "scale" && !(x > 0)))
        throw file_error(meta, type + " " + v.dump() + " must be finite (and a scale positive)");
      if (type == "scale") {
        scale[k] *= x;
        shift[k] *= x;
      } else {
        shift[k] += x;
      }
    }
  }
}

Index3 xyz(const Array& a, const std::vector<std::int64_t>& v) {
  return {v[static_cast<std::size_t>(a.dim_x)], v[static_cast<std::size_t>(a.dim_y)],
          a.dim_z >= 0 ? v[static_cast<std::size_t>(a.dim_z)] : 1};
}

std::array<double, 3> parse_color(const std::string& hex, bool& ok) {
  ok = hex.size() == 6 && hex.find_first_not_of("0123456789abcdefABCDEF") == std::string::npos;
  if (!ok) return {1, 1, 1};
  const auto v = std::stoul(hex, nullptr, 16);
  return {static_cast<double>((v >> 16) & 255) / 255.0, static_cast<double>((v >> 8) & 255) / 255.0,
          static_cast<double>(v & 255) / 255.0};
}

void parse_omero(const json& omero, StoreInfo& info) {
  if (!omero.is_object() || !omero.contains("channels") || !omero["channels"].is_array()) return;
  for (const auto& c : omero["channels"]) {
    Channel ch;
    if (!c.is_object()) continue;
    if (c.contains("label") && c["label"].is_string()) ch.label = c["label"].get<std::string>();
    if (c.contains("color") && c["color"].is_string())
      ch.color = parse_color(c["color"].get<std::string>(), ch.has_color);
    if (c.contains("window") && c["window"].is_object()) {
      const auto& w = c["window"];
      if (w.contains("start") && w["start"].is_number() && w.contains("end") &&
          w["end"].is_number()) {
        ch.window = {w["start"].get<double>(), w["end"].get<double>()};
        ch.has_window = std::isfinite(ch.window[0]) && std::isfinite(ch.window[1]);
      }
    }
    info.channel_info.push_back(ch);
  }
}

}  // namespace

}  // namespace detail

bool is_store(const std::string& path) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return false;
  for (const char* f : {".zgroup", ".zattrs", ".zarray", "zarr.json"})
    if (fs::is_regular_file(fs::path(path) / f, ec)) return true;
  return false;
}

Store Store::open(const std::string& path) {
  using namespace detail;
  std::error_code ec;
  if (path.find('\0') != std::string::npos)
    throw UserError("invalid_field", "volume.path", "volume.path contains a NUL byte");
  if (!fs::exists(path, ec)) throw UserError("not_found", path, path + ": no such store");
  if (!fs::is_directory(path, ec)) throw file_error(path, "a Zarr store is a folder");
  const std::string root = fs::weakly_canonical(fs::absolute(path), ec).string();
  if (ec) throw file_error(path, "cannot resolve the folder: " + ec.message());
  auto info = std::make_shared<StoreInfo>();
  info->path = path;

  // The group's attributes (where the multiscales live) and the format of its arrays.
  json attrs;
  std::string attrs_file;
  bool plain_array = false;
  const std::string v3 = path + "/zarr.json";
  if (fs::is_regular_file(v3, ec)) {
    info->zarr_format = 3;
    attrs_file = v3;
    const json j = read_json(v3);
    if (j.value("zarr_format", 0) != 3) throw file_error(v3, "zarr_format is not 3");
    plain_array = j.value("node_type", std::string()) == "array";
    attrs = j.contains("attributes") ? j["attributes"] : json::object();
    if (!attrs.is_object()) throw file_error(v3, "attributes is not an object");
    if (attrs.contains("ome")) {
      attrs = attrs["ome"];
      if (!attrs.is_object()) throw file_error(v3, "attributes.ome is not an object");
    }
  } else {
    info->zarr_format = 2;
    attrs_file = path + "/.zattrs";
    plain_array = fs::is_regular_file(path + "/.zarray", ec);
    if (fs::is_regular_file(attrs_file, ec)) {
      attrs = read_json(attrs_file);
    } else if (!plain_array) {
      throw file_error(path, "no zarr.json, .zattrs or .zarray: not a Zarr store");
    }
  }

  // Every level's array, with its axes, scale and translation.
  std::vector<Array> arrays;
  std::vector<std::vector<double>> scales, shifts;
  std::vector<Axis> axes;
  auto open_array = [&](const std::string& rel) {
    const std::string dir = rel.empty() ? path : path + "/" + rel;
    check_inside(root, dir);
    if (info->zarr_format == 2) return parse_v2_array(dir);
    const std::string meta = dir + "/zarr.json";
    check_inside(root, meta);
    const json j = read_json(meta);
    if (j.value("zarr_format", 0) != 3) throw file_error(meta, "zarr_format is not 3");
    return parse_v3_array(dir, j, meta);
  };
  try {
    if (attrs.is_object() && attrs.contains("multiscales")) {
      const auto& list = attrs["multiscales"];
      if (!list.is_array() || list.empty())
        throw file_error(attrs_file, "multiscales is not a list of at least one entry");
      if (list.size() > 1)
        info->notes.push_back("the store lists " + std::to_string(list.size()) +
                              " multiscales: the first is read");
      const json& ms = list[0];
      info->ngff_version = ms.value("version", attrs.value("version", std::string()));
      const auto& datasets = ms.at("datasets");
      if (!datasets.is_array() || datasets.empty())
        throw file_error(attrs_file, "multiscales[0].datasets lists no level");
      if (datasets.size() > 64) throw file_error(attrs_file, "more than 64 levels");
      for (const auto& d : datasets) {
        arrays.push_back(open_array(checked_relative(attrs_file, d.at("path").get<std::string>())));
        const int nd = arrays.back().nd;
        std::vector<double> scale(static_cast<std::size_t>(nd), 1.0), shift(scale.size(), 0.0);
        if (d.contains("coordinateTransformations"))
          apply_transforms(attrs_file, d["coordinateTransformations"], nd, scale, shift);
        if (ms.contains("coordinateTransformations"))
          apply_transforms(attrs_file, ms["coordinateTransformations"], nd, scale, shift);
        scales.push_back(scale);
        shifts.push_back(shift);
      }
      axes = parse_axes(attrs_file, ms, arrays[0].nd, info->notes);
    } else if (plain_array) {
      arrays.push_back(open_array(""));
      scales.emplace_back(static_cast<std::size_t>(arrays[0].nd), 1.0);
      shifts.emplace_back(static_cast<std::size_t>(arrays[0].nd), 0.0);
      axes = parse_axes(attrs_file, json::object(), arrays[0].nd, info->notes);
      info->notes.push_back("a plain Zarr array (no multiscales): one level, spacing 1 1 1");
    } else {
      throw file_error(attrs_file, "no multiscales metadata: not an OME-Zarr image");
    }
    if (attrs.is_object() && attrs.contains("omero")) parse_omero(attrs["omero"], *info);
  } catch (const json::exception& e) {
    throw file_error(attrs_file, std::string("unexpected metadata: ") + e.what());
  }

  // Every level must be the same image at another resolution.
  const Array& first = arrays[0];
  for (auto& a : arrays) {
    if (a.nd != first.nd)
      throw file_error(a.meta, "has " + std::to_string(a.nd) + " dimensions, level 0 has " +
                                   std::to_string(first.nd));
    if (a.type != first.type)
      throw file_error(a.meta, std::string("holds ") + to_string(a.type) + ", level 0 holds " +
                                   to_string(first.type));
    assign_axes(attrs_file, axes, a);
    for (int d : {a.dim_t, a.dim_c})
      if (d >= 0 &&
          a.shape[static_cast<std::size_t>(d)] != first.shape[static_cast<std::size_t>(d)])
        throw file_error(a.meta, "its time or channel count differs from level 0's");
    product_bytes(a.meta, a.chunk, dtype_size(a.type), "one chunk");
    a.root = root;
  }
  if (first.dim_c >= 0 && first.shape[static_cast<std::size_t>(first.dim_c)] > 4096)
    throw file_error(first.meta, "more than 4096 channels");
  if (first.dim_t >= 0 && first.shape[static_cast<std::size_t>(first.dim_t)] > (1 << 24))
    throw file_error(first.meta, "more than 2^24 time points");
  info->type = first.type;
  info->channels =
      first.dim_c >= 0 ? static_cast<int>(first.shape[static_cast<std::size_t>(first.dim_c)]) : 1;
  info->times =
      first.dim_t >= 0 ? static_cast<int>(first.shape[static_cast<std::size_t>(first.dim_t)]) : 1;
  // The unit of x, else of the first spatial axis that has one.
  info->unit = axes[static_cast<std::size_t>(first.dim_x)].unit;
  for (int d : {first.dim_z, first.dim_y})
    if (info->unit.empty() && d >= 0) info->unit = axes[static_cast<std::size_t>(d)].unit;
  for (std::size_t i = 0; i < arrays.size(); ++i) {
    const Array& a = arrays[i];
    Level l;
    l.path = a.dir.size() > path.size() ? a.dir.substr(path.size() + 1) : "";
    l.dims = detail::xyz(a, a.shape);
    l.chunk = detail::xyz(a, a.chunk);
    l.sharded = a.sharded;
    for (int k = 0; k < 3; ++k) {
      const int d = k == 0 ? a.dim_x : k == 1 ? a.dim_y : a.dim_z;
      l.spacing[static_cast<std::size_t>(k)] =
          d >= 0 ? scales[i][static_cast<std::size_t>(d)] : 1.0;
      l.origin[static_cast<std::size_t>(k)] = d >= 0 ? shifts[i][static_cast<std::size_t>(d)] : 0.0;
    }
    info->levels.push_back(l);
  }
  Store s;
  s.info_ = info;
  for (auto& a : arrays) s.arrays_.push_back(std::make_shared<const Array>(std::move(a)));
  return s;
}

namespace detail {
namespace {

std::string chunk_key(const Array& a, const std::vector<std::int64_t>& g) {
  std::string key = a.default_keys ? "c" : "";
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (!key.empty()) key += a.separator;
    key += std::to_string(g[i]);
  }
  return a.dir + "/" + key;
}

// `n` bytes of `file` from `offset` into `out`; false when the file does not exist.
bool read_file(const Array& a, const std::string& file, std::size_t offset, std::size_t n,
               std::vector<std::byte>& out) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return false;
  check_inside(a.root, file);
  if (!fs::is_regular_file(file, ec)) throw file_error(file, "not a regular file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw file_error(file, "cannot open the chunk");
  in.seekg(static_cast<std::streamoff>(offset));
  out.resize(n);
  in.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(n));
  const auto got = static_cast<std::size_t>(std::max<std::streamsize>(in.gcount(), 0));
  if (got != n)
    throw file_error(file, "truncated: " + std::to_string(n) + " bytes expected at byte " +
                               std::to_string(offset) + ", " + std::to_string(got) + " found");
  return true;
}

// Buffers one box read reuses from chunk to chunk: the chunk's bytes as stored, and two for the
// decoding steps to ping-pong between.
struct Scratch {
  std::vector<std::byte> encoded, a, b;
};

// Decodes scratch.encoded through `p` into samples of `shape` (native order, C order) and returns
// them (one of the scratch buffers).
const std::vector<std::byte>& decode(const Array& a, const Pipeline& p, Scratch& scratch,
                                     std::size_t expected, const std::vector<std::int64_t>& shape,
                                     const std::string& file) {
  std::vector<std::byte>* cur = &scratch.encoded;
  std::vector<std::byte>* next = &scratch.a;
  for (const auto& step : p.steps) {
    if (step.crc) {
      check_crc32c(*cur, file);
      continue;
    }
    decompress(step.compressor, *cur, expected, file, *next);
    cur = next;
    next = cur == &scratch.a ? &scratch.b : &scratch.a;
  }
  std::vector<std::byte>& bytes = *cur;
  if (bytes.size() != expected)
    throw file_error(file, "decodes to " + std::to_string(bytes.size()) + " bytes, the chunk's " +
                               "shape and type need " + std::to_string(expected));
  const std::size_t w = dtype_size(a.type);
  if (p.big_endian != (std::endian::native == std::endian::big) && w > 1)
    for (std::size_t i = 0; i < bytes.size(); i += w)
      std::reverse(bytes.begin() + static_cast<std::ptrdiff_t>(i),
                   bytes.begin() + static_cast<std::ptrdiff_t>(i + w));
  if (p.order.empty()) return bytes;
  std::vector<std::byte>& out = *next;
  out.resize(bytes.size());
  // Encoded axis i is decoded axis order[i]: walk the decoded chunk in C order and fetch each
  // sample from its place in the encoded one.
  const std::size_t nd = shape.size();
  std::vector<std::int64_t> estride(nd, 1);
  for (std::size_t i = nd - 1; i > 0; --i)
    estride[i - 1] = estride[i] * shape[static_cast<std::size_t>(p.order[i])];
  std::vector<std::int64_t> stride_of(nd);  // encoded stride of each decoded axis
  for (std::size_t i = 0; i < nd; ++i) stride_of[static_cast<std::size_t>(p.order[i])] = estride[i];
  std::vector<std::int64_t> d(nd, 0);
  const std::size_t count = bytes.size() / w;
  for (std::size_t n = 0; n < count; ++n) {
    std::int64_t e = 0;
    for (std::size_t i = 0; i < nd; ++i) e += d[i] * stride_of[i];
    std::memcpy(out.data() + n * w, bytes.data() + static_cast<std::size_t>(e) * w, w);
    for (std::size_t i = nd; i-- > 0;) {
      if (++d[i] < shape[i]) break;
      d[i] = 0;
    }
  }
  return out;
}

// A shard's index: (offset, nbytes) per inner chunk, C order; empty entries are all ones.
struct ShardIndex {
  std::vector<std::uint64_t> entries;
  std::size_t file_size = 0;
};

std::optional<ShardIndex> read_index(const Array& a, const std::string& file, std::int64_t n) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return std::nullopt;
  check_inside(a.root, file);
  const auto size = static_cast<std::size_t>(fs::file_size(file, ec));
  if (ec) throw file_error(file, "cannot read the shard: " + ec.message());
  std::size_t crc = 0;
  for (const auto& s : a.index.steps) crc += s.crc ? 4 : 0;
  const std::size_t bytes = static_cast<std::size_t>(n) * 16 + crc;
  if (size < bytes)
    throw file_error(file, "truncated shard: " + std::to_string(size) +
                               " bytes, its index alone needs " + std::to_string(bytes));
  std::vector<std::byte> raw;
  read_file(a, file, a.index_at_end ? size - bytes : 0, bytes, raw);
  for (const auto& s : a.index.steps)
    if (s.crc) check_crc32c(raw, file + " (shard index)");
  ShardIndex idx;
  idx.file_size = size;
  idx.entries.resize(static_cast<std::size_t>(n) * 2);
  for (std::size_t i = 0; i < idx.entries.size(); ++i) {
    std::uint64_t v = 0;
    for (int b = 0; b < 8; ++b) {
      const auto byte = static_cast<std::uint8_t>(raw[i * 8 + static_cast<std::size_t>(b)]);
      if (a.index.big_endian) {
        v = (v << 8) | byte;
      } else {
        v |= std::uint64_t{byte} << (8 * b);
      }
    }
    idx.entries[i] = v;
  }
  return idx;
}

// Reads the encoded bytes of one decoded unit at grid position `g` into `out`; false when it is
// missing (fill).
bool unit_bytes(const Array& a, const std::vector<std::int64_t>& g, std::size_t expected,
                std::map<std::string, std::optional<ShardIndex>>& shards, std::string& file,
                std::vector<std::byte>& out) {
  // No encoding makes a chunk more than twice its samples (blosc's and zstd's worst cases are a
  // few dozen bytes over); a bigger file is refused before it is read.
  const std::size_t cap = expected * 2 + 4096;
  if (!a.sharded) {
    file = chunk_key(a, g);
    std::error_code ec;
    if (!fs::exists(file, ec)) return false;
    const auto size = static_cast<std::size_t>(fs::file_size(file, ec));
    if (ec) throw file_error(file, "cannot read the chunk: " + ec.message());
    if (size > cap)
      throw file_error(file, "chunk file of " + std::to_string(size) +
                                 " bytes, far more than its " + std::to_string(expected) +
                                 " decoded bytes need");
    return read_file(a, file, 0, size, out);
  }
  std::vector<std::int64_t> s(g.size());
  std::int64_t local = 0, n = 1;
  for (std::size_t i = 0; i < g.size(); ++i) {
    const std::int64_t per = a.shard[i] / a.chunk[i];
    s[i] = g[i] / per;
    local = local * per + g[i] % per;
    n *= per;
  }
  file = chunk_key(a, s);
  auto it = shards.find(file);
  if (it == shards.end()) it = shards.emplace(file, read_index(a, file, n)).first;
  if (!it->second) return false;
  const ShardIndex& idx = *it->second;
  const std::uint64_t offset = idx.entries[static_cast<std::size_t>(local) * 2];
  const std::uint64_t nbytes = idx.entries[static_cast<std::size_t>(local) * 2 + 1];
  constexpr auto kEmpty = std::numeric_limits<std::uint64_t>::max();
  if (offset == kEmpty && nbytes == kEmpty) return false;
  if (offset > idx.file_size || nbytes > idx.file_size - offset)
    throw file_error(file, "shard index entry " + std::to_string(local) + " (offset " +
                               std::to_string(offset) + ", " + std::to_string(nbytes) +
                               " bytes) lies past the shard's " + std::to_string(idx.file_size) +
                               " bytes");
  if (nbytes > cap)
    throw file_error(file, "inner chunk " + std::to_string(local) + " of " +
                               std::to_string(nbytes) + " bytes, far more than its " +
                               std::to_string(expected) + " decoded bytes need");
  file += " (inner chunk " + std::to_string(local) + ")";
  return read_file(a, chunk_key(a, s), static_cast<std::size_t>(offset),
                   static_cast<std::size_t>(nbytes), out);
}

}  // namespace
}  // namespace detail

void Store::read_region(int level, int channel, int time, const Region& box,
                        std::span<std::byte> out) const {
  using namespace detail;
  const StoreInfo& in = *info_;
  if (level < 0 || level >= static_cast<int>(arrays_.size()))
    throw field_error("volume.level", "level " + std::to_string(level) + " does not exist: " +
                                          in.path + " has " + std::to_string(arrays_.size()));
  if (channel < 0 || channel >= in.channels)
    throw field_error("volume.channel", "channel " + std::to_string(channel) + " does not exist: " +
                                            in.path + " has " + std::to_string(in.channels));
  if (time < 0 || time >= in.times)
    throw field_error("volume.time", "time point " + std::to_string(time) + " does not exist: " +
                                         in.path + " holds " + std::to_string(in.times));
  const Array& a = *arrays_[static_cast<std::size_t>(level)];
  const Index3 dims = in.levels[static_cast<std::size_t>(level)].dims;
  for (int k = 0; k < 3; ++k)
    if (box.lo[static_cast<std::size_t>(k)] < 0 ||
        box.hi[static_cast<std::size_t>(k)] > dims[static_cast<std::size_t>(k)] ||
        box.lo[static_cast<std::size_t>(k)] >= box.hi[static_cast<std::size_t>(k)])
      throw field_error("volume.region",
                        std::string("the box along ") + "xyz"[k] + " is not inside the level's " +
                            std::to_string(dims[static_cast<std::size_t>(k)]) + " voxels");
  const std::size_t w = dtype_size(a.type);
  const Index3 size = box.size();
  if (out.size() != static_cast<std::size_t>(box.voxels()) * w)
    throw std::invalid_argument("zarr::Store::read_region(): output size does not match the box");

  const auto nd = static_cast<std::size_t>(a.nd);
  const std::size_t expected = product_bytes(a.meta, a.chunk, w, "one chunk");
  std::vector<std::int64_t> stride(nd, 1);  // of a decoded chunk, in samples
  for (std::size_t i = nd - 1; i > 0; --i) stride[i - 1] = stride[i] * a.chunk[i];
  const int dims_of_axis[3] = {a.dim_x, a.dim_y, a.dim_z};

  // The chunk grid range each spatial axis of the box touches.
  Index3 g0{0, 0, 0}, g1{0, 0, 0};
  for (int k = 0; k < 3; ++k) {
    const int d = dims_of_axis[k];
    const auto kk = static_cast<std::size_t>(k);
    if (d < 0) continue;
    const auto c = a.chunk[static_cast<std::size_t>(d)];
    g0[kk] = box.lo[kk] / c;
    g1[kk] = (box.hi[kk] - 1) / c;
  }
  // Each chunk costs a file lookup even when missing: a box of millions of tiny chunks would hold
  // a thread for minutes (a 2048^3 store of 32^3 chunks has 262144).
  const std::int64_t touched = (g1[0] - g0[0] + 1) * (g1[1] - g0[1] + 1) * (g1[2] - g0[2] + 1);
  if (touched > kMaxChunksPerRead)
    throw file_error(a.meta, "the box touches " + std::to_string(touched) + " chunks, more than " +
                                 std::to_string(kMaxChunksPerRead) +
                                 " (chunks this small make a slow store: rechunk it)");
  std::map<std::string, std::optional<ShardIndex>> shards;
  Scratch scratch;
  std::vector<std::int64_t> g(nd, 0), base(nd, 0);
  if (a.dim_t >= 0)
    g[static_cast<std::size_t>(a.dim_t)] = time / a.chunk[static_cast<std::size_t>(a.dim_t)];
  if (a.dim_c >= 0)
    g[static_cast<std::size_t>(a.dim_c)] = channel / a.chunk[static_cast<std::size_t>(a.dim_c)];
  for (std::int64_t gz = g0[2]; gz <= g1[2]; ++gz)
    for (std::int64_t gy = g0[1]; gy <= g1[1]; ++gy)
      for (std::int64_t gx = g0[0]; gx <= g1[0]; ++gx) {
        const Index3 gi{gx, gy, gz};
        for (int k = 0; k < 3; ++k)
          if (dims_of_axis[k] >= 0)
            g[static_cast<std::size_t>(dims_of_axis[k])] = gi[static_cast<std::size_t>(k)];
        for (std::size_t i = 0; i < nd; ++i) base[i] = g[i] * a.chunk[i];
        std::string file;
        const bool encoded = unit_bytes(a, g, expected, shards, file, scratch.encoded);
        const std::vector<std::byte>& samples =
            encoded ? decode(a, a.pipeline, scratch, expected, a.chunk, file) : scratch.encoded;
        // The part of the box in this chunk, in level coordinates.
        Index3 lo{}, hi{};
        for (int k = 0; k < 3; ++k) {
          const auto kk = static_cast<std::size_t>(k);
          const int d = dims_of_axis[k];
          const std::int64_t c0 = d >= 0 ? base[static_cast<std::size_t>(d)] : 0;
          const std::int64_t c1 = d >= 0 ? c0 + a.chunk[static_cast<std::size_t>(d)] : 1;
          lo[kk] = std::max(box.lo[kk], c0);
          hi[kk] = std::min(box.hi[kk], c1);
        }
        std::int64_t fixed = 0;  // the t and c offsets inside the chunk
        if (a.dim_t >= 0) {
          const auto d = static_cast<std::size_t>(a.dim_t);
          fixed += (time - base[d]) * stride[d];
        }
        if (a.dim_c >= 0) {
          const auto d = static_cast<std::size_t>(a.dim_c);
          fixed += (channel - base[d]) * stride[d];
        }
        auto local = [&](int k, std::int64_t v) {
          const int d = dims_of_axis[k];
          if (d < 0) return std::int64_t{0};
          const auto dd = static_cast<std::size_t>(d);
          return (v - base[dd]) * stride[dd];
        };
        const std::int64_t sx = a.dim_x >= 0 ? stride[static_cast<std::size_t>(a.dim_x)] : 0;
        for (std::int64_t z = lo[2]; z < hi[2]; ++z)
          for (std::int64_t y = lo[1]; y < hi[1]; ++y) {
            std::byte* dst =
                out.data() +
                static_cast<std::size_t>(((z - box.lo[2]) * size[1] + (y - box.lo[1])) * size[0] +
                                         (lo[0] - box.lo[0])) *
                    w;
            const std::size_t run = static_cast<std::size_t>(hi[0] - lo[0]);
            if (!encoded) {
              for (std::size_t i = 0; i < run; ++i) std::memcpy(dst + i * w, a.fill.data(), w);
              continue;
            }
            const std::int64_t at = fixed + local(2, z) + local(1, y) + local(0, lo[0]);
            const std::byte* src = samples.data() + static_cast<std::size_t>(at) * w;
            if (sx == 1) {
              std::memcpy(dst, src, run * w);
            } else {
              for (std::size_t i = 0; i < run; ++i)
                std::memcpy(dst + i * w, src + static_cast<std::size_t>(sx) * i * w, w);
            }
          }
      }
}

}  // namespace ivie::zarr
