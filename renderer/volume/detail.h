// Internals shared by the volume loaders: file sample types, size and budget checks, byte
// streams (plain and gzip), plane readers, and the step from raw sample buffers to a Volume.
// Depends on: load.h, renderer/zarr/zarr.h (its sample types).
#pragma once
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "renderer/volume/load.h"
#include "renderer/zarr/zarr.h"

namespace ivie::volume {

// Sample types as stored in files. Signed types are read into unsigned fields of the same width
// and converted by finish_volume().
enum class FileType { uint8, int8, uint16, int16, float32 };

// Refuses a path with an embedded NUL byte (the operating system would open what comes before
// it): a UserError "invalid_field" naming `field` (the scene's "volume.path" for a volume).
void check_path(const std::string& path, const std::string& field);
// Text read from a file, fit to quote in a message: printable ASCII kept, every other byte as
// \xNN (so the message is valid UTF-8 whatever the file holds), cut after `max` bytes.
std::string printable(std::string_view text, std::size_t max = 80);

// Bytes per sample of a file type.
std::size_t file_type_size(FileType t);
// The usual short name ("uint8", "int16", ...).
const char* to_string(FileType t);
// The file type holding the samples of a loaded type.
FileType file_type_of(SampleType t);
// What a volume of this file type is loaded as; for a signed type the widest outcome (float32).
SampleType loaded_type(FileType t);
// The field type the raw samples are read into: same width, unsigned for signed types.
SampleType storage_type(FileType t);

// An info with the name taken from `path`, everything else from the arguments; throws like
// checked_bytes() for zero dims or an overflowing size.
VolumeInfo make_info(const std::string& path, std::string format, Dims dims, int channels,
                     FileType type, Spacing spacing, std::string unit);

// dims * channels * sample_bytes, refusing zero or negative dims, a channel count below 1 and
// overflow with a file_error that names `path`.
std::size_t checked_bytes(const std::string& path, Dims dims, int channels,
                          std::size_t sample_bytes);
// Throws a "too_large" UserError naming `path` when `bytes` exceed the budget.
void check_budget(const std::string& path, std::size_t bytes, const LoadOptions& options);

// Zeroed fields for every channel of `info`, in the storage type of `type`; the budget is checked
// before anything is allocated.
std::vector<Field> allocate_channels(const std::string& path, const VolumeInfo& info, FileType type,
                                     const LoadOptions& options);
// Swaps every `width`-byte word of `bytes` (width 1 does nothing).
void swap_bytes(std::span<std::byte> bytes, std::size_t width);
// Turns raw fields into the volume: signed data becomes unsigned when no sample is negative (the
// same bits), float32 otherwise (exact for 8 and 16 bits); ranges are filled, channels shared.
Volume finish_volume(const std::string& path, std::vector<Field> fields, FileType type,
                     VolumeInfo info, const LoadOptions& options);

// A unit as the contract spells it: "micron", "um", "\u00B5m", "μm" all become "µm", and so on;
// an unknown unit is kept as printable() shows it.
std::string normalize_unit(const std::string& unit);
// Metres per `unit` (normalised) or 0 when unknown.
double unit_in_metres(const std::string& unit);
// The whole string as a finite double, or a file_error naming `path` and `what`.
double parse_number(const std::string& path, const std::string& what, const std::string& text);
// The whole string as an integer, or a file_error naming `path` and `what`.
std::int64_t parse_integer(const std::string& path, const std::string& what,
                           const std::string& text);
// The size of a file in bytes, or a file_error when it cannot be read.
std::size_t file_size_of(const std::string& path);

// A sequential stream of sample bytes that throws a file_error naming the file when it ends early.
class ByteSource {
 public:
  virtual ~ByteSource() = default;
  // Fills `out` completely or throws.
  virtual void read(std::span<std::byte> out) = 0;
  // Throws a file_error when the stream holds more samples than were read: a compressed stream
  // that inflates past its header's size is a lie, found by inflating one byte more, not all.
  virtual void finish() {}
};

// Bytes of a regular file from `offset` on (a FIFO or a device is refused: it could block).
std::unique_ptr<ByteSource> open_plain(const std::string& path, std::size_t offset);
// The gzip- (or zlib-) decompressed bytes of a file from `offset` on.
std::unique_ptr<ByteSource> open_gzip(const std::string& path, std::size_t offset);

// Reads `channels` fields from `source`: interleaved (channel fastest) or one block per channel,
// swapping bytes when the file's byte order is not the machine's.
void read_channels(ByteSource& source, std::vector<Field>& fields, bool interleaved, bool swap);
// The same into one buffer per channel (all of one size, a multiple of `width`).
void read_samples(ByteSource& source, std::span<const std::span<std::byte>> out, std::size_t width,
                  bool interleaved, bool swap);

// A file's planes read one at a time, so a conversion never holds the volume (ivie-convert).
class PlaneReader {
 public:
  virtual ~PlaneReader() = default;
  // The file's header, as probe_volume() gives it.
  const VolumeInfo& info() const { return info_; }
  // The type the samples are stored in (signed ones stay signed).
  FileType type() const { return type_; }
  // Plane z of time point t of every channel: out[c] receives nx * ny samples of type(), x
  // fastest, in the machine's byte order. Planes are asked for in order (time points, then z),
  // as a gzip stream can only be read; a truncated or corrupt file throws a file_error.
  virtual void read_plane(int t, std::int64_t z, std::span<const std::span<std::byte>> out) = 0;

 protected:
  VolumeInfo info_;
  FileType type_ = FileType::uint8;
};

// The plane readers of a TIFF or NRRD file (chosen as load_volume() chooses) and of a raw file.
std::unique_ptr<PlaneReader> open_planes(const std::string& path);
std::unique_ptr<PlaneReader> open_raw_planes(const std::string& path, const RawSpec& spec);
std::unique_ptr<PlaneReader> open_tiff_planes(const std::string& path);
std::unique_ptr<PlaneReader> open_nrrd_planes(const std::string& path);

// The Zarr data type of a file type (ome_zarr.cpp).
zarr::DType zarr_type(FileType t);

// Format loaders (tiff.cpp, nrrd.cpp, zarr.cpp).
VolumeInfo probe_tiff(const std::string& path);
Volume load_tiff(const std::string& path, const LoadOptions& options);
VolumeInfo probe_nrrd(const std::string& path);
Volume load_nrrd(const std::string& path, const LoadOptions& options);
// A folder that holds a Zarr store's metadata (zarr.json, .zattrs or .zarray).
bool is_zarr_store(const std::string& path);
VolumeInfo probe_zarr(const std::string& path);
Volume load_zarr(const std::string& path, const LoadOptions& options);
Volume load_zarr_region(const std::string& path, const LevelRegion& region,
                        const LoadOptions& options);

}  // namespace ivie::volume
