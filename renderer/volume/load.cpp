// Loader dispatch, raw files, and the checks, byte streams and conversions every format shares.
// Depends on: detail.h (libtiff and NRRD code live in tiff.cpp and nrrd.cpp), zlib.
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "renderer/core/errors.h"
#include "renderer/core/text.h"
#include "renderer/volume/detail.h"

using namespace std::string_literals;

namespace ivie {

std::size_t VolumeInfo::bytes() const {
  std::size_t n = sample_size(type) * static_cast<std::size_t>(channels);
  for (auto d : dims) n *= static_cast<std::size_t>(d);
  return n;
}

std::size_t VolumeInfo::load_bytes() const {
  // finish_volume() converts one channel at a time: the last one's integers live beside all the
  // floats. A file with no negative sample needs less (it stays at its width).
  for (const auto t : {volume::FileType::int8, volume::FileType::int16})
    if (type == SampleType::float32 && file_type == volume::to_string(t))
      return bytes() + bytes() / sample_size(type) / static_cast<std::size_t>(channels) *
                           volume::file_type_size(t);
  return bytes();
}

std::size_t VolumeInfo::load_bytes(std::size_t budget) const {
  return at_level(level_for(budget)).load_bytes();
}

int VolumeInfo::level_for(std::size_t budget) const {
  const int n = static_cast<int>(levels.size());
  for (int i = 0; i < n; ++i)
    if (at_level(i).load_bytes() <= budget) return i;
  return std::max(0, n - 1);
}

std::vector<LevelInfo> VolumeInfo::levels_or_one() const {
  if (!levels.empty()) return levels;
  return {LevelInfo{dims, spacing}};
}

VolumeInfo VolumeInfo::at_level(int i) const {
  if (i <= 0 || levels.empty()) return *this;
  VolumeInfo out = *this;
  const auto& l = levels.at(static_cast<std::size_t>(i));
  out.dims = l.dims;
  // Field::box() is [0, (n-1) s]: the spacing that makes the level's box level 0's. An axis the
  // level has one sample of keeps its own spacing (its slab is drawn one unit thick anyway).
  for (std::size_t a = 0; a < 3; ++a)
    out.spacing[a] = l.dims[a] > 1 && dims[a] > 1 ? spacing[a] * static_cast<double>(dims[a] - 1) /
                                                        static_cast<double>(l.dims[a] - 1)
                                                  : l.spacing[a];
  return out;
}

namespace volume {

void check_path(const std::string& path, const std::string& field) {
  if (path.find('\0') != std::string::npos)
    throw UserError(
        "invalid_field", field,
        field + ": '" + printable(path) + "' contains a NUL byte, which no file name can");
}

std::string printable(std::string_view text, std::size_t max) {
  std::string out;
  for (std::size_t i = 0; i < std::min(text.size(), max); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7F) {
      out += static_cast<char>(c);
    } else {
      static const char* hex = "0123456789ABCDEF";
      out += {'\\', 'x', hex[c >> 4], hex[c & 15]};
    }
  }
  if (text.size() > max) out += "...";
  return out;
}

std::size_t file_type_size(FileType t) {
  switch (t) {
    case FileType::uint8:
    case FileType::int8:
      return 1;
    case FileType::uint16:
    case FileType::int16:
      return 2;
    case FileType::float32:
      return 4;
  }
  return 0;
}

const char* to_string(FileType t) {
  switch (t) {
    case FileType::uint8:
      return "uint8";
    case FileType::int8:
      return "int8";
    case FileType::uint16:
      return "uint16";
    case FileType::int16:
      return "int16";
    case FileType::float32:
      return "float32";
  }
  return "?";
}

FileType file_type_of(SampleType t) {
  switch (t) {
    case SampleType::uint8:
      return FileType::uint8;
    case SampleType::uint16:
      return FileType::uint16;
    case SampleType::float32:
      return FileType::float32;
  }
  return FileType::uint8;
}

SampleType loaded_type(FileType t) {
  return t == FileType::int8 || t == FileType::int16 ? SampleType::float32 : storage_type(t);
}

SampleType storage_type(FileType t) {
  switch (t) {
    case FileType::uint8:
    case FileType::int8:
      return SampleType::uint8;
    case FileType::uint16:
    case FileType::int16:
      return SampleType::uint16;
    case FileType::float32:
      return SampleType::float32;
  }
  return SampleType::uint8;
}

VolumeInfo make_info(const std::string& path, std::string format, Dims dims, int channels,
                     FileType type, Spacing spacing, std::string unit) {
  // Refuses zero dims and sizes that overflow: a listing must not show an impossible volume.
  checked_bytes(path, dims, channels, file_type_size(type));
  for (int a = 0; a < 3; ++a)
    if (!(spacing[a] > 0) || !std::isfinite(spacing[a]))
      throw file_error(path, std::string("spacing of axis ") + "xyz"[a] + " is " +
                                 std::to_string(spacing[a]) + ": must be positive and finite");
  VolumeInfo info;
  info.name = std::filesystem::path(path).filename().string();
  info.format = std::move(format);
  info.dims = dims;
  info.channels = channels;
  info.type = loaded_type(type);
  info.file_type = to_string(type);
  info.spacing = spacing;
  info.unit = std::move(unit);
  if (type == FileType::int8 || type == FileType::int16)
    info.notes.push_back(std::string("signed ") + to_string(type) +
                         " samples: loaded as unsigned when none is negative, else as float32");
  return info;
}

std::size_t checked_bytes(const std::string& path, Dims dims, int channels,
                          std::size_t sample_bytes) {
  for (int a = 0; a < 3; ++a)
    if (dims[a] <= 0)
      throw file_error(path, "dimension " + std::string(1, "xyz"[a]) + " is " +
                                 std::to_string(dims[a]) + ": every dimension must be at least 1");
  if (channels < 1)
    throw file_error(path, "channel count is " + std::to_string(channels) + ": must be at least 1");
  std::size_t n = sample_bytes * static_cast<std::size_t>(channels);
  for (auto d : dims) {
    if (__builtin_mul_overflow(n, static_cast<std::size_t>(d), &n))
      throw UserError("too_large", path, path + ": the declared size overflows 64 bits");
  }
  return n;
}

void check_budget(const std::string& path, std::size_t bytes, const LoadOptions& options) {
  if (bytes > options.memory_budget)
    throw UserError("too_large", path,
                    path + ": the samples need " + std::to_string(bytes) +
                        " bytes, more than the memory budget of " +
                        std::to_string(options.memory_budget) + " bytes");
}

std::vector<Field> allocate_channels(const std::string& path, const VolumeInfo& info, FileType type,
                                     const LoadOptions& options) {
  if (options.time < 0 || options.time >= info.times)
    throw field_error("volume.time", "time point " + std::to_string(options.time) +
                                         " does not exist: " + path + " holds " +
                                         std::to_string(info.times) + " (0 to " +
                                         std::to_string(info.times - 1) + ")");
  check_budget(path, checked_bytes(path, info.dims, info.channels, file_type_size(type)), options);
  std::vector<Field> fields;
  fields.reserve(static_cast<std::size_t>(info.channels));
  for (int c = 0; c < info.channels; ++c)
    fields.push_back(make_field(info.dims, info.spacing, storage_type(type)));
  return fields;
}

void swap_bytes(std::span<std::byte> bytes, std::size_t width) {
  assert(bytes.size() % width == 0 && "volume::swap_bytes(): size not a multiple of the width");
  if (width == 1) return;
  for (std::size_t i = 0; i < bytes.size(); i += width)
    std::reverse(bytes.begin() + static_cast<std::ptrdiff_t>(i),
                 bytes.begin() + static_cast<std::ptrdiff_t>(i + width));
}

namespace {

template <class Signed>
bool any_negative(const std::vector<Field>& fields) {
  for (const auto& f : fields)
    for (auto v : f.samples<std::make_unsigned_t<Signed>>())
      if (static_cast<Signed>(v) < 0) return true;
  return false;
}

template <class Signed>
Field signed_to_float(const Field& in) {
  Field out = make_field(in.dims, in.spacing, SampleType::float32);
  auto dst = out.samples_mut<float>();
  auto src = in.samples<std::make_unsigned_t<Signed>>();
  for (std::size_t i = 0; i < src.size(); ++i) dst[i] = static_cast<Signed>(src[i]);
  return out;
}

template <class Signed>
void convert_signed(const std::string& path, std::vector<Field>& fields, VolumeInfo& info,
                    const LoadOptions& options) {
  if (!any_negative<Signed>(fields)) {
    // Non-negative two's-complement values have the same bits as the unsigned ones: no copy.
    info.type = fields.front().type;
    return;
  }
  // The float copies live beside the integer ones while converting, one channel at a time.
  check_budget(path, info.bytes() + fields.front().bytes.size(), options);
  for (auto& f : fields) f = signed_to_float<Signed>(f);
  info.type = SampleType::float32;
}

}  // namespace

Volume finish_volume(const std::string& path, std::vector<Field> fields, FileType type,
                     VolumeInfo info, const LoadOptions& options) {
  assert(!fields.empty() && "volume::finish_volume(): no channels");
  if (type == FileType::int8) convert_signed<std::int8_t>(path, fields, info, options);
  if (type == FileType::int16) convert_signed<std::int16_t>(path, fields, info, options);
  Volume v;
  v.name = info.name;
  v.unit = info.unit;
  v.notes = info.notes;
  v.channel_colors = info.channel_colors;
  v.channel_windows = info.channel_windows;
  for (auto& f : fields) {
    finish_field(f);
    v.channels.push_back(std::make_shared<const Field>(std::move(f)));
  }
  return v;
}

std::string normalize_unit(const std::string& unit) {
  static const std::vector<std::pair<std::vector<std::string>, std::string>> names = {
      {{"micron", "microns", "micrometer", "micrometre", "um", "\\u00B5m", "\\u00b5m", "\xC2\xB5m",
        "\xCE\xBCm", "µm"},
       "µm"},
      {{"nanometer", "nanometre", "nm"}, "nm"},
      {{"millimeter", "millimetre", "mm"}, "mm"},
      {{"centimeter", "centimetre", "cm"}, "cm"},
      {{"meter", "metre", "m"}, "m"},
      {{"inch", "inches", "in"}, "inch"},
      {{"pixel", "pixels", ""}, ""},
  };
  for (const auto& [aliases, name] : names)
    if (std::find(aliases.begin(), aliases.end(), unit) != aliases.end()) return name;
  return printable(unit);  // the file's word, safe to show and to put into JSON
}

double unit_in_metres(const std::string& unit) {
  if (unit == "nm") return 1e-9;
  if (unit == "µm") return 1e-6;
  if (unit == "mm") return 1e-3;
  if (unit == "cm") return 1e-2;
  if (unit == "m") return 1.0;
  if (unit == "inch") return 0.0254;
  return 0.0;
}

double parse_number(const std::string& path, const std::string& what, const std::string& text) {
  const auto v = ivie::parse_number(text);
  if (!v) throw file_error(path, what + ": '" + printable(text) + "' is not a number");
  return *v;
}

std::int64_t parse_integer(const std::string& path, const std::string& what,
                           const std::string& text) {
  std::size_t used = 0;
  long long v = 0;
  try {
    v = std::stoll(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || text.find_first_not_of(" \t\r", used) != std::string::npos)
    throw file_error(path, what + ": '" + printable(text) + "' is not an integer");
  return v;
}

std::size_t file_size_of(const std::string& path) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw file_error(path, "cannot read the file: " + ec.message());
  return static_cast<std::size_t>(size);
}

namespace {

std::ifstream open_at(const std::string& path, std::size_t offset) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw file_error(path, "not a regular file (a folder, device or pipe cannot hold a volume)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw file_error(path, "cannot open the file");
  in.seekg(static_cast<std::streamoff>(offset));
  if (!in) throw file_error(path, "cannot seek to byte " + std::to_string(offset));
  return in;
}

class PlainSource final : public ByteSource {
 public:
  PlainSource(const std::string& path, std::size_t offset)
      : path_(path), in_(open_at(path, offset)), offset_(offset) {}
  void read(std::span<std::byte> out) override {
    in_.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(out.size()));
    const auto got = static_cast<std::size_t>(in_.gcount());
    if (got != out.size())
      throw file_error(path_, "truncated: the data ends at byte " + std::to_string(offset_ + got) +
                                  ", " + std::to_string(out.size() - got) + " bytes too early");
    offset_ += got;
  }

 private:
  std::string path_;
  std::ifstream in_;
  std::size_t offset_;
};

// zlib's inflate over the file in 256 KiB chunks: no copy of the whole compressed stream.
class GzipSource final : public ByteSource {
 public:
  GzipSource(const std::string& path, std::size_t offset)
      : path_(path), in_(open_at(path, offset)), buffer_(256 << 10) {
    // 15 + 32: the largest window, and zlib detects a gzip or a zlib header by itself.
    if (inflateInit2(&z_, 15 + 32) != Z_OK) throw file_error(path_, "zlib cannot start");
  }
  ~GzipSource() override { inflateEnd(&z_); }
  GzipSource(const GzipSource&) = delete;
  GzipSource& operator=(const GzipSource&) = delete;

  void read(std::span<std::byte> out) override {
    z_.next_out = reinterpret_cast<Bytef*>(out.data());
    std::size_t left = out.size();
    while (left > 0) {
      if (z_.avail_in == 0 && !refill())
        throw file_error(path_, "truncated: the gzip data ends " + std::to_string(left) +
                                    " bytes before the declared size");
      const auto chunk = static_cast<uInt>(std::min<std::size_t>(left, 1u << 30));
      z_.avail_out = chunk;
      const int rc = inflate(&z_, Z_NO_FLUSH);
      left -= chunk - z_.avail_out;
      if (rc == Z_STREAM_END) {
        // Concatenated gzip members (as `cat a.gz b.gz` makes) are one stream.
        if (left > 0 && inflateReset(&z_) != Z_OK) throw file_error(path_, "zlib reset failed");
      } else if (rc != Z_OK && rc != Z_BUF_ERROR) {
        corrupt();
      }
    }
    declared_ += out.size();
  }

  void finish() override {
    // One byte more than declared is enough to know the header lied; the rest is never inflated.
    // Bytes after the last member that are not gzip (padding some writers add) are ignored.
    Bytef extra = 0;
    for (;;) {
      if (z_.avail_in == 0 && !refill()) return;
      z_.next_out = &extra;
      z_.avail_out = 1;
      const int rc = inflate(&z_, Z_NO_FLUSH);
      if (z_.avail_out == 0)
        throw file_error(path_, "the gzip data holds more than the " + std::to_string(declared_) +
                                    " bytes the header declares");
      if (rc == Z_STREAM_END) {
        if (inflateReset(&z_) != Z_OK) throw file_error(path_, "zlib reset failed");
      } else if (rc == Z_DATA_ERROR) {
        return;  // not another gzip member: trailing bytes
      } else if (rc != Z_OK && rc != Z_BUF_ERROR) {
        corrupt();
      }
    }
  }

 private:
  [[noreturn]] void corrupt() const {
    throw file_error(path_, std::string("corrupt gzip data: ") + (z_.msg ? z_.msg : "zlib error"));
  }
  bool refill() {
    in_.read(reinterpret_cast<char*>(buffer_.data()), static_cast<std::streamsize>(buffer_.size()));
    z_.next_in = buffer_.data();
    z_.avail_in = static_cast<uInt>(in_.gcount());
    return z_.avail_in > 0;
  }

  std::string path_;
  std::ifstream in_;
  std::vector<Bytef> buffer_;
  z_stream z_{};
  std::size_t declared_ = 0;  // bytes read so far: what the header promised
};

}  // namespace

std::unique_ptr<ByteSource> open_plain(const std::string& path, std::size_t offset) {
  return std::make_unique<PlainSource>(path, offset);
}

std::unique_ptr<ByteSource> open_gzip(const std::string& path, std::size_t offset) {
  return std::make_unique<GzipSource>(path, offset);
}

void read_samples(ByteSource& source, std::span<const std::span<std::byte>> out, std::size_t width,
                  bool interleaved, bool swap) {
  assert(!out.empty() && "volume::read_samples(): no channels");
  if (!interleaved || out.size() == 1) {
    for (const auto& o : out) {
      source.read(o);
      if (swap) swap_bytes(o, width);
    }
    return;
  }
  // Channel fastest: read a run of voxels at a time and scatter it, so no second full copy.
  const std::size_t channels = out.size();
  const std::size_t voxels = out.front().size() / width;
  const std::size_t run = std::max<std::size_t>(1, (1u << 20) / (width * channels));
  std::vector<std::byte> chunk;
  for (std::size_t v0 = 0; v0 < voxels; v0 += run) {
    const std::size_t n = std::min(run, voxels - v0);
    chunk.resize(n * channels * width);
    source.read(chunk);
    if (swap) swap_bytes(chunk, width);
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t c = 0; c < channels; ++c)
        std::memcpy(out[c].data() + (v0 + i) * width, chunk.data() + (i * channels + c) * width,
                    width);
  }
}

void read_channels(ByteSource& source, std::vector<Field>& fields, bool interleaved, bool swap) {
  assert(!fields.empty() && "volume::read_channels(): no fields");
  std::vector<std::span<std::byte>> out;
  for (auto& f : fields) out.emplace_back(f.bytes);
  read_samples(source, out, sample_size(fields.front().type), interleaved, swap);
}

namespace {

// A raw file's planes: one stream per channel, each through its own block.
class RawPlanes final : public PlaneReader {
 public:
  RawPlanes(const std::string& path, const RawSpec& spec, VolumeInfo info) {
    info_ = std::move(info);
    type_ = file_type_of(spec.type);
    const std::size_t block =
        checked_bytes(path, spec.dims, 1, sample_size(spec.type));  // one channel
    for (int c = 0; c < spec.channels; ++c)
      sources_.push_back(open_plain(path, spec.header_bytes + static_cast<std::size_t>(c) * block));
    swap_ = spec.big_endian != (std::endian::native == std::endian::big);
  }

  void read_plane(int, std::int64_t, std::span<const std::span<std::byte>> out) override {
    for (std::size_t c = 0; c < out.size(); ++c)
      read_samples(*sources_[c], out.subspan(c, 1), file_type_size(type_), false, swap_);
  }

 private:
  std::vector<std::unique_ptr<ByteSource>> sources_;
  bool swap_ = false;
};

}  // namespace

}  // namespace volume

namespace {

enum class Format { tiff, nrrd, zarr, unknown };

Format sniff(const std::string& path) {
  volume::check_path(path, "volume.path");
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw UserError("not_found", path, path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) {
    if (volume::is_zarr_store(path)) return Format::zarr;
    throw file_error(
        path,
        "not a regular file (a folder is a volume only as an OME-Zarr store, NAME.zarr "
        "or NAME.ome.zarr holding zarr.json, .zattrs or .zarray)");
  }
  if (!std::filesystem::is_regular_file(path, ec))
    throw file_error(path, "not a regular file (a folder, device or pipe cannot hold a volume)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw file_error(path, "cannot open the file");
  char magic[8] = {};
  in.read(magic, sizeof magic);
  const auto got = static_cast<std::size_t>(in.gcount());
  const std::string m(magic, got);
  if (m.starts_with("II*\0"s) || m.starts_with("MM\0*"s) || m.starts_with("II+\0"s) ||
      m.starts_with("MM\0+"s))
    return Format::tiff;
  if (m.starts_with("NRRD000")) return Format::nrrd;

  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (got == 0) throw file_error(path, "the file is empty");
  if (ext == ".tif" || ext == ".tiff")
    throw file_error(path, "wrong magic bytes for a TIFF file (expected II*\\0 or MM\\0*)");
  if (ext == ".nrrd" || ext == ".nhdr")
    throw file_error(path, "wrong magic bytes for a NRRD file (expected NRRD000x)");
  if (ext == ".raw")
    throw file_error(path,
                     "a raw file has no header: load it with explicit dims, type and "
                     "spacing (load_raw)");
  const std::string what = ext.empty() ? "the file" : "the '" + ext + "' file";
  throw file_error(path, "unsupported format: " + what +
                             " is neither TIFF nor NRRD (supported: TIFF, OME-TIFF, NRRD, raw)");
}

}  // namespace

Volume load_volume(const std::string& path, const LoadOptions& options) {
  switch (sniff(path)) {
    case Format::tiff:
      return volume::load_tiff(path, options);
    case Format::zarr:
      return volume::load_zarr(path, options);
    default:
      return volume::load_nrrd(path, options);
  }
}

Volume load_volume_region(const std::string& path, const LevelRegion& region,
                          const LoadOptions& options) {
  if (sniff(path) != Format::zarr)
    throw field_error("volume.level", std::filesystem::path(path).filename().string() +
                                          " is not a pyramid: only OME-Zarr stores have levels "
                                          "and regions to read");
  return volume::load_zarr_region(path, region, options);
}

VolumeInfo probe_volume(const std::string& path) {
  switch (sniff(path)) {
    case Format::tiff:
      return volume::probe_tiff(path);
    case Format::zarr:
      return volume::probe_zarr(path);
    default:
      return volume::probe_nrrd(path);
  }
}

bool is_volume_folder(const std::string& path) {
  return path.find('\0') == std::string::npos && volume::is_zarr_store(path);
}

namespace {

// A raw file's info, once the file is known to hold what `spec` says.
VolumeInfo raw_info(const std::string& path, const RawSpec& spec) {
  volume::check_path(path, "volume.path");
  auto info = volume::make_info(path, "raw", spec.dims, spec.channels,
                                volume::file_type_of(spec.type), spec.spacing, "");
  const std::size_t need =
      volume::checked_bytes(path, spec.dims, spec.channels, sample_size(spec.type));
  const std::size_t have = volume::file_size_of(path);
  if (have < spec.header_bytes || have - spec.header_bytes < need)
    throw file_error(path, "truncated: " + std::to_string(spec.header_bytes) +
                               " header bytes and " + std::to_string(need) +
                               " sample bytes expected, the file has " + std::to_string(have));
  return info;
}

}  // namespace

Volume load_raw(const std::string& path, const RawSpec& spec, const LoadOptions& options) {
  volume::check_path(path, "volume.path");
  // The budget before the file's size: a declared volume too large is that, whatever the file.
  volume::check_budget(
      path, volume::checked_bytes(path, spec.dims, spec.channels, sample_size(spec.type)), options);
  const auto type = volume::file_type_of(spec.type);
  auto info = raw_info(path, spec);
  auto fields = volume::allocate_channels(path, info, type, options);
  auto source = volume::open_plain(path, spec.header_bytes);
  const bool swap = spec.big_endian != (std::endian::native == std::endian::big);
  volume::read_channels(*source, fields, false, swap);
  return volume::finish_volume(path, std::move(fields), type, std::move(info), options);
}

namespace volume {

std::unique_ptr<PlaneReader> open_planes(const std::string& path) {
  switch (sniff(path)) {
    case Format::tiff:
      return open_tiff_planes(path);
    case Format::zarr:
      throw file_error(path, "already an OME-Zarr store (ivie-convert reads TIFF, NRRD and raw)");
    default:
      return open_nrrd_planes(path);
  }
}

std::unique_ptr<PlaneReader> open_raw_planes(const std::string& path, const RawSpec& spec) {
  return std::make_unique<RawPlanes>(path, spec, raw_info(path, spec));
}

}  // namespace volume

VolumeInfo describe_volume(const Volume& v, const std::string& format) {
  VolumeInfo info;
  info.name = v.name;
  info.format = format;
  info.dims = v.dims();
  info.spacing = v.spacing();
  info.unit = v.unit;
  info.type = v.type();
  info.file_type = to_string(v.type());
  info.channels = v.channel_count();
  info.notes = v.notes;
  info.channel_colors = v.channel_colors;
  info.channel_windows = v.channel_windows;
  return info;
}

}  // namespace ivie
