// The OME-Zarr v0.5 pyramid writer: the level plan, the plane-by-plane mean cascade, chunk files
// (bytes + zstd/blosc, all-fill chunks left out) and the zarr.json metadata written last.
// Depends on: writer.h, codecs.h, renderer/core/errors.h; nlohmann_json.
#include "renderer/zarr/writer.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>
#include <utility>

#include "renderer/core/errors.h"
#include "renderer/zarr/codecs.h"

namespace ivie::zarr {

namespace fs = std::filesystem;
using detail::Compressor;
using nlohmann::json;

const char* to_string(Codec c) {
  static const char* const names[] = {"zstd", "blosc", "none"};  // in Codec's order
  return names[static_cast<int>(c)];
}

Index3 default_chunk(DType t) {
  // 64 planes deep, so a slab of 64 input planes completes a row of chunks; x and y doubled
  // together while the chunk stays within 1 MiB.
  Index3 c{64, 64, 64};
  while (c[0] * c[1] * 4 * c[2] * static_cast<std::int64_t>(dtype_size(t)) <= (1 << 20)) {
    c[0] *= 2;
    c[1] *= 2;
  }
  return c;
}

namespace {

// An axis is halved with the finest when its spacing is within this factor of the finest's.
constexpr double kHalvingRatio = 1.5;
constexpr std::size_t kMaxLevels = 64;  // what the reader opens

// Which axes the level after `prev` halves (the rule plan_pyramid() states).
std::array<bool, 3> axes_to_halve(const Level& prev) {
  double finest = std::numeric_limits<double>::infinity();
  for (std::size_t a = 0; a < 3; ++a)
    if (prev.dims[a] > 1) finest = std::min(finest, prev.spacing[a]);
  std::array<bool, 3> h{};
  // The relative slack keeps spacings equal but for rounding (0.1 * 3 vs 0.3) on the same side.
  for (std::size_t a = 0; a < 3; ++a)
    h[a] = prev.dims[a] > 1 && prev.spacing[a] <= finest * kHalvingRatio * (1 + 1e-9);
  return h;
}

void check_spec(const PyramidSpec& s) {
  for (std::size_t a = 0; a < 3; ++a) {
    if (s.dims[a] < 1)
      throw UserError("invalid_field", "dims",
                      std::string("the volume has ") + std::to_string(s.dims[a]) +
                          " voxels along " + "xyz"[a] + ": at least 1 is needed");
    if (!(s.spacing[a] > 0) || !std::isfinite(s.spacing[a]))
      throw UserError("invalid_field", "spacing",
                      std::string("the spacing along ") + "xyz"[a] + " is " +
                          std::to_string(s.spacing[a]) + ": it must be positive and finite");
    if (s.chunk[a] < 0 || s.chunk[a] > 4096)
      throw UserError("invalid_field", "chunk",
                      "a chunk side of " + std::to_string(s.chunk[a]) + " (1 to 4096)");
  }
  if (s.channels < 1 || s.channels > 4096)
    throw UserError("invalid_field", "channels",
                    std::to_string(s.channels) + " channels (1 to 4096 are written)");
  if (s.times < 1) throw UserError("invalid_field", "times", "no time point to write");
  if (s.top < 1) throw UserError("invalid_field", "top", "the top level needs at least 1 voxel");
  if (s.slab_budget < 1) throw UserError("invalid_field", "slab_budget", "no memory for a slab");
}

}  // namespace

std::vector<Level> plan_pyramid(const PyramidSpec& spec) {
  check_spec(spec);
  Index3 chunk = default_chunk(spec.type);
  // Wide planes: the default chunk gets thinner (and as much wider) until the slabs of level 0,
  // every channel's, fit the budget.
  const auto plane_bytes = static_cast<double>(spec.dims[0] * spec.dims[1]) *
                           static_cast<double>(dtype_size(spec.type) * spec.channels);
  while (chunk[2] > 1 &&
         plane_bytes * static_cast<double>(chunk[2]) > static_cast<double>(spec.slab_budget)) {
    chunk[2] /= 2;
    chunk[chunk[0] <= chunk[1] ? 0 : 1] *= 2;
  }
  for (std::size_t a = 0; a < 3; ++a)
    if (spec.chunk[a] > 0) chunk[a] = spec.chunk[a];
  std::vector<Level> out;
  Level l;
  l.dims = spec.dims;
  l.spacing = spec.spacing;
  for (;;) {
    l.path = std::to_string(out.size());
    for (std::size_t a = 0; a < 3; ++a) l.chunk[a] = std::min(chunk[a], l.dims[a]);
    out.push_back(l);
    if (std::max({l.dims[0], l.dims[1], l.dims[2]}) <= spec.top || out.size() == kMaxLevels) break;
    const auto h = axes_to_halve(l);
    for (std::size_t a = 0; a < 3; ++a) {
      if (!h[a]) continue;
      l.origin[a] += l.spacing[a] / 2;
      l.spacing[a] *= 2;
      l.dims[a] = (l.dims[a] + 1) / 2;
    }
  }
  return out;
}

namespace {

// Calls f(T{}) with the C++ type of `t`'s samples.
template <class F>
void with_type(DType t, F&& f) {
  switch (t) {
    case DType::uint8:
      return f(std::uint8_t{});
    case DType::int8:
      return f(std::int8_t{});
    case DType::uint16:
      return f(std::uint16_t{});
    case DType::int16:
      return f(std::int16_t{});
    case DType::float32:
      return f(float{});
  }
}

// A mean as a sample: integers rounded to nearest (halves away from zero; with 1, 2, 4 or 8
// samples a mean is exact in a double, so the rounding is too), float32 as the nearest float.
template <class T>
T from_mean(double v) {
  if constexpr (std::is_floating_point_v<T>) {
    return static_cast<T>(v);
  } else {
    const double r = std::round(v);
    return static_cast<T>(std::clamp(r, static_cast<double>(std::numeric_limits<T>::min()),
                                     static_cast<double>(std::numeric_limits<T>::max())));
  }
}

// Adds one plane of the finer level (nx x ny, type T) into the sums of the coarser level's plane
// (nx1 wide), halving x and y where `h` says.
template <class T>
void accumulate(const std::byte* plane, std::int64_t nx, std::int64_t ny, std::array<bool, 3> h,
                std::int64_t nx1, std::vector<double>& sums) {
  const auto* src = reinterpret_cast<const T*>(plane);
  const int sy = h[1] ? 1 : 0;
  for (std::int64_t y = 0; y < ny; ++y) {
    double* dst = sums.data() + (y >> sy) * nx1;
    const T* row = src + y * nx;
    if (!h[0]) {
      for (std::int64_t x = 0; x < nx; ++x) dst[x] += static_cast<double>(row[x]);
      continue;
    }
    std::int64_t x = 0;
    for (; x + 1 < nx; x += 2)
      dst[x / 2] += static_cast<double>(row[x]) + static_cast<double>(row[x + 1]);
    if (x < nx) dst[x / 2] += static_cast<double>(row[x]);
  }
}

// Widens [lo, hi] to the finite samples of a plane.
template <class T>
void widen_range(const std::byte* plane, std::size_t n, double& lo, double& hi) {
  const auto* p = reinterpret_cast<const T*>(plane);
  if constexpr (std::is_floating_point_v<T>) {
    for (std::size_t i = 0; i < n; ++i)
      if (std::isfinite(p[i])) {
        lo = std::min(lo, static_cast<double>(p[i]));
        hi = std::max(hi, static_cast<double>(p[i]));
      }
  } else {
    if (n == 0) return;
    T a = p[0], b = p[0];
    for (std::size_t i = 1; i < n; ++i) {
      a = std::min(a, p[i]);
      b = std::max(b, p[i]);
    }
    lo = std::min(lo, static_cast<double>(a));
    hi = std::max(hi, static_cast<double>(b));
  }
}

// The coarser plane from its sums: each divided by the number of finer samples it holds (fewer
// at an odd edge).
template <class T>
void mean_plane(const std::vector<double>& sums, std::int64_t nx, std::int64_t ny,
                std::array<bool, 3> h, int planes, std::int64_t nx1, std::int64_t ny1,
                std::byte* out) {
  auto* dst = reinterpret_cast<T*>(out);
  for (std::int64_t y = 0; y < ny1; ++y) {
    const std::int64_t cy = h[1] ? std::min<std::int64_t>(2, ny - 2 * y) : 1;
    for (std::int64_t x = 0; x < nx1; ++x) {
      const std::int64_t cx = h[0] ? std::min<std::int64_t>(2, nx - 2 * x) : 1;
      dst[y * nx1 + x] = from_mean<T>(sums[static_cast<std::size_t>(y * nx1 + x)] /
                                      static_cast<double>(cx * cy * planes));
    }
  }
}

// One level of one channel's cascade.
struct Stage {
  std::vector<std::byte> slab;  // chunk-depth planes of this level
  std::int64_t slab_z0 = 0;     // the level's z of the slab's first plane
  std::int64_t next_z = 0;      // the plane expected next
  std::vector<double> sums;     // the next level's plane being summed
  int planes = 0;               // planes of this level in `sums`
  std::vector<std::byte> down;  // the next level's finished plane
};

// One channel's progress: the time point it is in, and every level's stage.
struct Lane {
  int t = 0;
  std::vector<Stage> stages;
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
};

std::string hex_color(const std::array<double, 3>& rgb) {
  static const char* digits = "0123456789ABCDEF";
  std::string s;
  for (double v : rgb) {
    const auto b = static_cast<unsigned>(std::lround(std::clamp(v, 0.0, 1.0) * 255));
    s += digits[b >> 4];
    s += digits[b & 15];
  }
  return s;
}

void write_file(const std::string& file, const void* data, std::size_t n) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw file_error(file, "cannot be created");
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(n));
  out.close();
  if (!out) throw file_error(file, "cannot be written (is the disk full?)");
}

}  // namespace

struct PyramidWriter::State {
  std::string path, partial;
  PyramidSpec spec;
  std::vector<Level> levels;
  std::vector<std::array<bool, 3>> halves;  // halves[k]: the axes level k + 1 halves of level k
  std::vector<Lane> lanes;                  // one per channel
  Compressor compressor = Compressor::zstd;
  std::size_t width = 1;
  Stats stats;
  bool finished = false;
  // What each thread of a flush reuses from chunk to chunk, and counts.
  struct Worker {
    std::vector<std::byte> chunk, encoded;
    Stats stats;
  };
  std::vector<Worker> workers;

  void push(Lane& lane, int c, std::size_t k, std::int64_t z, const std::byte* plane);
  void flush(const Lane& lane, int c, std::size_t k, std::int64_t planes);
  std::string chunk_file(int t, int c, std::size_t k, const Index3& g) const;
  json array_metadata(std::size_t k) const;
  json group_metadata() const;
};

PyramidWriter::PyramidWriter(std::string path, PyramidSpec spec) : s_(std::make_unique<State>()) {
  State& s = *s_;
  s.levels = plan_pyramid(spec);
  s.path = std::move(path);
  s.partial = s.path + ".partial";
  s.spec = std::move(spec);
  s.width = dtype_size(s.spec.type);
  s.compressor = s.spec.codec == Codec::zstd    ? Compressor::zstd
                 : s.spec.codec == Codec::blosc ? Compressor::blosc
                                                : Compressor::none;
  std::error_code ec;
  if (fs::exists(s.path, ec) || fs::is_symlink(s.path, ec))
    throw UserError("exists", s.path,
                    s.path +
                        ": already exists (nothing is overwritten: remove it or name another "
                        "output)");
  if (fs::exists(s.partial, ec))
    throw UserError("exists", s.partial,
                    s.partial +
                        ": already exists, left by a conversion that did not finish "
                        "(remove it)");
  const fs::path parent = fs::absolute(s.path, ec).parent_path();
  if (!fs::is_directory(parent, ec))
    throw UserError("not_found", s.path,
                    s.path + ": the folder " + parent.string() + " does not exist");
  for (std::size_t k = 1; k < s.levels.size(); ++k)
    s.halves.push_back(axes_to_halve(s.levels[k - 1]));
  s.workers.resize(s.spec.threads > 0 ? static_cast<std::size_t>(s.spec.threads)
                                      : std::max(1u, std::thread::hardware_concurrency()));
  s.lanes.resize(static_cast<std::size_t>(s.spec.channels));
  for (auto& lane : s.lanes) {
    lane.stages.resize(s.levels.size());
    for (std::size_t k = 0; k < s.levels.size(); ++k) {
      const Level& l = s.levels[k];
      Stage& st = lane.stages[k];
      st.slab.resize(static_cast<std::size_t>(l.dims[0] * l.dims[1] * l.chunk[2]) * s.width);
      if (k + 1 < s.levels.size()) {
        const Level& n = s.levels[k + 1];
        st.sums.assign(static_cast<std::size_t>(n.dims[0] * n.dims[1]), 0.0);
        st.down.resize(st.sums.size() * s.width);
      }
    }
  }
  // Last: from here on the destructor removes it.
  if (!fs::create_directory(s.partial, ec))
    throw file_error(s.partial, "cannot be created: " + ec.message());
}

PyramidWriter::~PyramidWriter() {
  if (s_ && !s_->finished) {
    std::error_code ec;
    fs::remove_all(s_->partial, ec);  // best effort: an error is already on its way
  }
}

const std::vector<Level>& PyramidWriter::levels() const { return s_->levels; }

PyramidWriter::Stats PyramidWriter::stats() const { return s_->stats; }

void PyramidWriter::write_plane(int t, int c, std::int64_t z, std::span<const std::byte> plane) {
  State& s = *s_;
  if (s.finished) throw std::logic_error("zarr::PyramidWriter::write_plane(): after finish()");
  if (c < 0 || c >= s.spec.channels)
    throw std::logic_error("zarr::PyramidWriter::write_plane(): channel " + std::to_string(c) +
                           " does not exist");
  Lane& lane = s.lanes[static_cast<std::size_t>(c)];
  if (t != lane.t || z != lane.stages[0].next_z)
    throw std::logic_error("zarr::PyramidWriter::write_plane(): plane t " + std::to_string(t) +
                           " z " + std::to_string(z) + " of channel " + std::to_string(c) +
                           " out of order (expected t " + std::to_string(lane.t) + " z " +
                           std::to_string(lane.stages[0].next_z) + ")");
  const Index3& d = s.levels[0].dims;
  if (plane.size() != static_cast<std::size_t>(d[0] * d[1]) * s.width)
    throw std::logic_error("zarr::PyramidWriter::write_plane(): the plane's size is not nx*ny");
  with_type(s.spec.type, [&](auto v) {
    widen_range<decltype(v)>(plane.data(), plane.size() / s.width, lane.lo, lane.hi);
  });
  s.push(lane, c, 0, z, plane.data());
  if (lane.stages[0].next_z == d[2]) {
    // The time point is complete at every level: the next one starts from scratch.
    ++lane.t;
    for (auto& st : lane.stages) st.next_z = st.slab_z0 = 0;
  }
}

void PyramidWriter::State::push(Lane& lane, int c, std::size_t k, std::int64_t z,
                                const std::byte* plane) {
  const Level& l = levels[k];
  Stage& st = lane.stages[k];
  const auto plane_bytes = static_cast<std::size_t>(l.dims[0] * l.dims[1]) * width;
  std::memcpy(st.slab.data() + static_cast<std::size_t>(z - st.slab_z0) * plane_bytes, plane,
              plane_bytes);
  st.next_z = z + 1;
  if (z + 1 - st.slab_z0 == l.chunk[2] || z + 1 == l.dims[2]) {
    flush(lane, c, k, z + 1 - st.slab_z0);
    st.slab_z0 = z + 1;
  }
  if (k + 1 == levels.size()) return;
  const Level& n = levels[k + 1];
  const auto h = halves[k];
  with_type(spec.type, [&](auto v) {
    accumulate<decltype(v)>(plane, l.dims[0], l.dims[1], h, n.dims[0], st.sums);
  });
  ++st.planes;
  if (h[2] && z % 2 == 0 && z + 1 < l.dims[2]) return;  // its pair comes next
  with_type(spec.type, [&](auto v) {
    mean_plane<decltype(v)>(st.sums, l.dims[0], l.dims[1], h, st.planes, n.dims[0], n.dims[1],
                            st.down.data());
  });
  std::fill(st.sums.begin(), st.sums.end(), 0.0);
  st.planes = 0;
  push(lane, c, k + 1, h[2] ? z / 2 : z, st.down.data());
}

std::string PyramidWriter::State::chunk_file(int t, int c, std::size_t k, const Index3& g) const {
  std::string key = partial + "/" + levels[k].path + "/c";
  if (spec.times > 1) key += "/" + std::to_string(t);
  if (spec.channels > 1) key += "/" + std::to_string(c);
  return key + "/" + std::to_string(g[2]) + "/" + std::to_string(g[1]) + "/" + std::to_string(g[0]);
}

// Writes the row of chunks the slab of level k holds (its first `planes` planes are filled), the
// chunks shared out among the workers (compression is most of a conversion's time).
void PyramidWriter::State::flush(const Lane& lane, int c, std::size_t k, std::int64_t planes) {
  const Level& l = levels[k];
  const Stage& st = lane.stages[k];
  const Index3& ch = l.chunk;
  const std::int64_t nx = l.dims[0], ny = l.dims[1];
  const std::int64_t gz = st.slab_z0 / ch[2];
  const std::int64_t ngx = (nx + ch[0] - 1) / ch[0], ngy = (ny + ch[1] - 1) / ch[1];
  // The folders first (one per row of chunks): the workers only write files.
  for (std::int64_t gy = 0; gy < ngy; ++gy) {
    const std::string dir = fs::path(chunk_file(lane.t, c, k, {0, gy, gz})).parent_path().string();
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw file_error(dir, "cannot be created: " + ec.message());
  }
  const auto chunk_bytes = static_cast<std::size_t>(ch[0] * ch[1] * ch[2]) * width;
  std::atomic<std::int64_t> next{0};
  auto work = [&](Worker& w) {
    for (std::int64_t i; (i = next++) < ngx * ngy;) {
      const std::int64_t gx = i % ngx, gy = i / ngx;
      const std::int64_t x0 = gx * ch[0], y0 = gy * ch[1];
      const auto run = static_cast<std::size_t>(std::min(ch[0], nx - x0)) * width;
      const std::int64_t rows = std::min(ch[1], ny - y0);
      // Edge chunks keep their full shape, padded with the fill value (Zarr's regular grid).
      w.chunk.resize(chunk_bytes);
      if (run < static_cast<std::size_t>(ch[0]) * width || rows < ch[1] || planes < ch[2])
        std::fill(w.chunk.begin(), w.chunk.end(), std::byte{0});
      for (std::int64_t z = 0; z < planes; ++z)
        for (std::int64_t y = 0; y < rows; ++y)
          std::memcpy(
              w.chunk.data() + static_cast<std::size_t>((z * ch[1] + y) * ch[0]) * width,
              st.slab.data() + static_cast<std::size_t>((z * ny + y0 + y) * nx + x0) * width, run);
      if (std::all_of(w.chunk.begin(), w.chunk.end(),
                      [](std::byte b) { return b == std::byte{0}; })) {
        ++w.stats.empty_chunks;
        continue;
      }
      if constexpr (std::endian::native == std::endian::big) {
        for (std::size_t b = 0; b < w.chunk.size(); b += width)
          std::reverse(w.chunk.begin() + static_cast<std::ptrdiff_t>(b),
                       w.chunk.begin() + static_cast<std::ptrdiff_t>(b + width));
      }
      detail::compress(compressor, w.chunk, width, w.encoded);
      write_file(chunk_file(lane.t, c, k, {gx, gy, gz}), w.encoded.data(), w.encoded.size());
      ++w.stats.chunks;
      w.stats.bytes += w.encoded.size();
    }
  };
  // A row of a few chunks is not worth a thread.
  const auto threads = static_cast<std::size_t>(
      std::clamp<std::int64_t>(ngx * ngy / 4, 1, static_cast<std::int64_t>(workers.size())));
  std::vector<std::exception_ptr> errors(threads);
  {
    std::vector<std::jthread> pool;
    for (std::size_t i = 1; i < threads; ++i)
      pool.emplace_back([&, i] {
        try {
          work(workers[i]);
        } catch (...) {
          errors[i] = std::current_exception();
          next = ngx * ngy;  // the others stop at their next chunk
        }
      });
    try {
      work(workers[0]);
    } catch (...) {
      errors[0] = std::current_exception();
      next = ngx * ngy;
    }
  }
  for (auto& w : workers) {
    stats.chunks += std::exchange(w.stats.chunks, 0);
    stats.empty_chunks += std::exchange(w.stats.empty_chunks, 0);
    stats.bytes += std::exchange(w.stats.bytes, 0);
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
}

json PyramidWriter::State::array_metadata(std::size_t k) const {
  const Level& l = levels[k];
  json shape = json::array(), chunks = json::array(), names = json::array();
  auto axis = [&](std::int64_t size, std::int64_t chunk, const char* name) {
    shape.push_back(size);
    chunks.push_back(chunk);
    names.push_back(name);
  };
  if (spec.times > 1) axis(spec.times, 1, "t");
  if (spec.channels > 1) axis(spec.channels, 1, "c");
  axis(l.dims[2], l.chunk[2], "z");
  axis(l.dims[1], l.chunk[1], "y");
  axis(l.dims[0], l.chunk[0], "x");
  json codecs = json::array({{{"name", "bytes"}, {"configuration", {{"endian", "little"}}}}});
  if (spec.codec == Codec::zstd)
    codecs.push_back(json{{"name", "zstd"},
                          {"configuration", {{"level", detail::kZstdLevel}, {"checksum", false}}}});
  if (spec.codec == Codec::blosc)
    codecs.push_back(json{{"name", "blosc"},
                          {"configuration",
                           {{"cname", detail::kBloscCname},
                            {"clevel", detail::kBloscLevel},
                            {"shuffle", "shuffle"},
                            {"typesize", width},
                            {"blocksize", 0}}}});
  return {{"zarr_format", 3},
          {"node_type", "array"},
          {"shape", shape},
          {"data_type", to_string(spec.type)},
          {"chunk_grid", {{"name", "regular"}, {"configuration", {{"chunk_shape", chunks}}}}},
          {"chunk_key_encoding", {{"name", "default"}, {"configuration", {{"separator", "/"}}}}},
          {"fill_value", 0},
          {"codecs", codecs},
          {"dimension_names", names},
          {"attributes", json::object()}};
}

json PyramidWriter::State::group_metadata() const {
  json axes = json::array();
  if (spec.times > 1) axes.push_back({{"name", "t"}, {"type", "time"}});
  if (spec.channels > 1) axes.push_back({{"name", "c"}, {"type", "channel"}});
  for (const char* name : {"z", "y", "x"}) {
    json a = {{"name", name}, {"type", "space"}};
    if (!spec.unit.empty()) a["unit"] = spec.unit;
    axes.push_back(a);
  }
  json datasets = json::array();
  for (const Level& l : levels) {
    json scale = json::array(), shift = json::array();
    for (int i = 0; i < (spec.times > 1) + (spec.channels > 1); ++i) {
      scale.push_back(1.0);
      shift.push_back(0.0);
    }
    for (std::size_t a = 3; a-- > 0;) {
      scale.push_back(l.spacing[a]);
      shift.push_back(l.origin[a]);
    }
    json transforms = json::array({{{"type", "scale"}, {"scale", scale}}});
    if (l.origin != std::array<double, 3>{0, 0, 0})
      transforms.push_back({{"type", "translation"}, {"translation", shift}});
    datasets.push_back({{"path", l.path}, {"coordinateTransformations", transforms}});
  }
  json ms = {{"axes", axes},
             {"datasets", datasets},
             {"type", "mean"},
             {"metadata",
              {{"method",
                "ivie::zarr::PyramidWriter: mean of 2x2x2 blocks (2x2x1 where z is "
                "coarser than x and y by more than 1.5x)"}}}};
  if (!spec.name.empty()) ms["name"] = spec.name;
  json ome = {{"version", "0.5"}, {"multiscales", json::array({ms})}};
  if (!spec.channel_info.empty()) {
    json channels = json::array();
    for (std::size_t c = 0; c < lanes.size(); ++c) {
      const Lane& lane = lanes[c];
      const double lo = lane.lo <= lane.hi ? lane.lo : 0, hi = lane.lo <= lane.hi ? lane.hi : 0;
      json ch = {{"label", "Channel " + std::to_string(c)},
                 {"active", true},
                 {"window", {{"min", lo}, {"max", hi}, {"start", lo}, {"end", hi}}}};
      if (c < spec.channel_info.size()) {
        const Channel& info = spec.channel_info[c];
        if (!info.label.empty()) ch["label"] = info.label;
        if (info.has_color) ch["color"] = hex_color(info.color);
      }
      channels.push_back(ch);
    }
    ome["omero"] = {{"channels", channels}};
  }
  return {{"zarr_format", 3}, {"node_type", "group"}, {"attributes", {{"ome", ome}}}};
}

void PyramidWriter::finish() {
  State& s = *s_;
  if (s.finished) throw std::logic_error("zarr::PyramidWriter::finish(): called twice");
  for (std::size_t c = 0; c < s.lanes.size(); ++c)
    if (s.lanes[c].t != s.spec.times)
      throw std::logic_error("zarr::PyramidWriter::finish(): channel " + std::to_string(c) +
                             " stopped at time point " + std::to_string(s.lanes[c].t) + " plane " +
                             std::to_string(s.lanes[c].stages[0].next_z));
  auto put = [](const std::string& file, const json& j) {
    const std::string text = j.dump(2) + "\n";
    write_file(file, text.data(), text.size());
  };
  for (std::size_t k = 0; k < s.levels.size(); ++k) {
    const std::string dir = s.partial + "/" + s.levels[k].path;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw file_error(dir, "cannot be created: " + ec.message());
    put(dir + "/zarr.json", s.array_metadata(k));
  }
  // The group's metadata last: without it the folder is no store.
  put(s.partial + "/zarr.json", s.group_metadata());
  std::error_code ec;
  if (fs::exists(s.path, ec))
    throw UserError("exists", s.path,
                    s.path +
                        ": appeared while converting (nothing is overwritten: the "
                        "conversion is dropped)");
  fs::rename(s.partial, s.path, ec);
  if (ec) throw file_error(s.path, "cannot rename " + s.partial + " to it: " + ec.message());
  s.finished = true;
}

}  // namespace ivie::zarr
