// Converting a TIFF, OME-TIFF, NRRD or raw file into an OME-Zarr v0.5 pyramid, streaming: the
// input is read a plane at a time and never held whole (what ivie-convert runs).
// Depends on: load.h (RawSpec, VolumeInfo), renderer/zarr/writer.h.
#pragma once
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "renderer/volume/load.h"
#include "renderer/zarr/writer.h"

namespace ivie {

// How far a conversion is.
struct ConvertProgress {
  std::int64_t planes = 0;  // input planes read (all channels of one z of one time point)
  std::int64_t total = 0;   // planes in the input
  std::uint64_t bytes = 0;  // input sample bytes read
  double seconds = 0;
};

struct ConvertOptions {
  std::int64_t chunk = 0;  // a cubic chunk of this side; 0: zarr::default_chunk() (about 1 MiB)
  zarr::Codec codec = zarr::Codec::zstd;
  std::optional<Spacing> spacing;   // replaces the file's
  std::optional<std::string> unit;  // replaces the file's ("µm", "micrometer", "nm", ...)
  std::optional<RawSpec> raw;       // the input is a headerless raw file laid out so
  std::int64_t top = 256;           // levels until the largest axis is at most this
  int threads = 0;                  // threads compressing chunks; 0: one per core
  // Called after every plane (a program shows it; it may throw to stop the conversion).
  std::function<void(const ConvertProgress&)> progress;
};

struct ConvertReport {
  VolumeInfo input;                 // the input's header (with the spacing and unit written)
  std::vector<zarr::Level> levels;  // what was written, finest first
  zarr::PyramidWriter::Stats stats;
  std::uint64_t bytes_read = 0;  // input sample bytes
  double seconds = 0;
  std::vector<std::string> notes;  // what was assumed (the input's notes, units left out)
};

// The NGFF name of a unit ("µm" -> "micrometer", ...), "" for none or one NGFF does not name.
std::string ngff_unit(const std::string& unit);

// Converts `in` into a store at `out` (written as `out`.partial and renamed when complete, so a
// failure leaves nothing at `out`; an existing `out` is refused). Throws UserError naming the
// input for an unreadable, truncated or unsupported file, or the output for one that cannot be
// written.
ConvertReport convert_to_ome_zarr(const std::string& in, const std::string& out,
                                  const ConvertOptions& options = {});

}  // namespace ivie
