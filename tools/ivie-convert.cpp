// ivie-convert: a TIFF, OME-TIFF, NRRD or raw file into an OME-Zarr v0.5 pyramid, streaming (the
// input is never held whole); progress and a summary on stderr. Depends on: renderer/volume
// (convert.h), tools/cli.
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "renderer/core/errors.h"
#include "renderer/volume/convert.h"
#include "tools/cli.h"

namespace {

using namespace ivie;

constexpr const char* kUsage =
    "usage: ivie-convert IN OUT.ome.zarr [--chunk N] [--codec zstd|blosc|none] [--spacing X,Y,Z]\n"
    "                    [--unit UNIT] [--threads N] [--quiet]\n"
    "  IN: TIFF, OME-TIFF or NRRD; a headerless raw file with --dims X,Y,Z --type "
    "uint8|uint16|float32\n"
    "      [--channels C] [--header-bytes N] [--big-endian]\n"
    "  OUT must not exist; it is written as OUT.partial and renamed when complete.";

UserError usage_error(const std::string& flag, const std::string& message) {
  return UserError("usage", flag, message + "\n" + kUsage);
}

std::int64_t parse_integer(const std::string& flag, const std::string& text, std::int64_t lo,
                           std::int64_t hi) {
  const double v = cli::parse_number(flag, text, kUsage);
  if (v != std::floor(v) || v < static_cast<double>(lo) || v > static_cast<double>(hi))
    throw usage_error(flag, flag + ": \"" + text + "\" is not an integer from " +
                                std::to_string(lo) + " to " + std::to_string(hi));
  return static_cast<std::int64_t>(v);
}

// "a,b,c" as three numbers.
std::array<double, 3> parse_triple(const std::string& flag, const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  for (std::string part; std::getline(ss, part, ',');)
    v.push_back(cli::parse_number(flag, part, kUsage));
  if (v.size() != 3)
    throw usage_error(flag, flag + ": \"" + text + "\" is not three numbers X,Y,Z");
  return {v[0], v[1], v[2]};
}

struct Args {
  std::string in, out;
  ConvertOptions options;
  bool quiet = false;
  std::optional<std::array<double, 3>> dims;
  std::string type;
  int channels = 1;
  std::size_t header_bytes = 0;
  bool big_endian = false, raw_flag = false;
};

Args parse_args(int argc, char** argv) {
  Args a;
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") {
      std::cout << kUsage << "\n";
      std::exit(0);
    }
    if (flag == "--quiet") {
      a.quiet = true;
      continue;
    }
    if (flag == "--big-endian") {
      a.big_endian = a.raw_flag = true;
      continue;
    }
    if (!flag.starts_with("--")) {
      positional.push_back(flag);
      continue;
    }
    if (i + 1 >= argc) throw usage_error(flag, flag + " needs a value");
    const std::string value = argv[++i];
    if (flag == "--chunk") {
      a.options.chunk = parse_integer(flag, value, 1, 4096);
    } else if (flag == "--codec") {
      if (value == "zstd")
        a.options.codec = zarr::Codec::zstd;
      else if (value == "blosc")
        a.options.codec = zarr::Codec::blosc;
      else if (value == "none")
        a.options.codec = zarr::Codec::none;
      else
        throw usage_error(flag, "--codec: \"" + value + "\" is not zstd, blosc or none");
    } else if (flag == "--spacing") {
      const auto s = parse_triple(flag, value);
      for (double x : s)
        if (!(x > 0) || !std::isfinite(x))
          throw usage_error(flag, "--spacing: every spacing must be positive");
      a.options.spacing = s;
    } else if (flag == "--threads") {
      a.options.threads = static_cast<int>(parse_integer(flag, value, 1, 256));
    } else if (flag == "--unit") {
      a.options.unit = value;
    } else if (flag == "--dims") {
      a.dims = parse_triple(flag, value);
      a.raw_flag = true;
    } else if (flag == "--type") {
      a.type = value;
      a.raw_flag = true;
    } else if (flag == "--channels") {
      a.channels = static_cast<int>(parse_integer(flag, value, 1, 1024));
      a.raw_flag = true;
    } else if (flag == "--header-bytes") {
      a.header_bytes =
          static_cast<std::size_t>(parse_integer(flag, value, 0, std::int64_t{1} << 50));
      a.raw_flag = true;
    } else {
      throw usage_error(flag, "unknown option " + flag);
    }
  }
  if (positional.size() != 2)
    throw usage_error("IN", "ivie-convert needs an input and an output, " +
                                std::to_string(positional.size()) + " given");
  a.in = positional[0];
  a.out = positional[1];
  std::string ext = std::filesystem::path(a.in).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (!a.raw_flag && ext == ".raw")
    throw usage_error("--dims", a.in +
                                    ": a raw input needs --dims X,Y,Z and --type (it has no "
                                    "header)");
  if (a.raw_flag) {
    if (!a.dims || a.type.empty())
      throw usage_error("--dims", "a raw input needs both --dims X,Y,Z and --type");
    RawSpec raw;
    for (std::size_t k = 0; k < 3; ++k) {
      const double d = (*a.dims)[k];
      if (d != std::floor(d) || d < 1 || d > 1e12)
        throw usage_error("--dims", "--dims: every dimension must be a whole number from 1");
      raw.dims[k] = static_cast<std::int64_t>(d);
    }
    if (a.type == "uint8")
      raw.type = SampleType::uint8;
    else if (a.type == "uint16")
      raw.type = SampleType::uint16;
    else if (a.type == "float32")
      raw.type = SampleType::float32;
    else
      throw usage_error("--type", "--type: \"" + a.type + "\" is not uint8, uint16 or float32");
    raw.channels = a.channels;
    raw.header_bytes = a.header_bytes;
    raw.big_endian = a.big_endian;
    if (a.options.spacing) raw.spacing = *a.options.spacing;
    a.options.raw = raw;
  }
  return a;
}

std::string dims_text(const zarr::Index3& d) {
  return std::to_string(d[0]) + "x" + std::to_string(d[1]) + "x" + std::to_string(d[2]);
}

int run(Args a) {
  // Progress: a line redrawn in place on a terminal, else a line every 10%.
  const bool tty = isatty(STDERR_FILENO) != 0;
  double shown_at = -1;
  std::int64_t shown_tenth = -1;
  if (!a.quiet)
    a.options.progress = [&](const ConvertProgress& p) {
      const auto tenth = p.planes * 10 / std::max<std::int64_t>(p.total, 1);
      const bool last = p.planes == p.total;
      if (tty ? p.seconds - shown_at < 0.5 && !last : tenth == shown_tenth) return;
      shown_at = p.seconds;
      shown_tenth = tenth;
      char line[160];
      std::snprintf(line, sizeof line, "ivie-convert: %3d%% (%lld of %lld planes, %.1f MB/s)",
                    static_cast<int>(100 * p.planes / std::max<std::int64_t>(p.total, 1)),
                    static_cast<long long>(p.planes), static_cast<long long>(p.total),
                    static_cast<double>(p.bytes) / 1e6 / std::max(p.seconds, 1e-9));
      std::cerr << (tty ? "\r" : "") << line << (tty && !last ? "" : "\n") << std::flush;
    };
  const ConvertReport r = convert_to_ome_zarr(a.in, a.out, a.options);
  if (a.quiet) return 0;
  for (const auto& n : r.notes) std::cerr << "ivie-convert: note: " << n << "\n";
  std::string levels;
  for (const auto& l : r.levels) levels += (levels.empty() ? "" : ", ") + dims_text(l.dims);
  char speed[200];
  std::snprintf(speed, sizeof speed,
                "%.1f MB read in %.2f s (%.1f MB/s); %llu chunks written (%llu all zero left out), "
                "%.1f MB",
                static_cast<double>(r.bytes_read) / 1e6, r.seconds,
                static_cast<double>(r.bytes_read) / 1e6 / std::max(r.seconds, 1e-9),
                static_cast<unsigned long long>(r.stats.chunks),
                static_cast<unsigned long long>(r.stats.empty_chunks),
                static_cast<double>(r.stats.bytes) / 1e6);
  std::cerr << "ivie-convert: " << a.out << ": " << r.levels.size() << " level(s) " << levels
            << "; chunks " << dims_text(r.levels.front().chunk) << "\nivie-convert: " << speed
            << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return ivie::cli::run("ivie-convert", [&] { return run(parse_args(argc, argv)); });
}
