// Files into OME-Zarr pyramids: a plane reader of the input feeding the pyramid writer, plane by
// plane, with the input's spacing, unit and channel colours. Depends on: convert.h, detail.h
// (plane readers), renderer/zarr/writer.h, renderer/core/errors.h.
#include "renderer/volume/convert.h"

#include <chrono>
#include <cmath>
#include <filesystem>

#include "renderer/core/errors.h"
#include "renderer/volume/detail.h"

namespace ivie {

std::string ngff_unit(const std::string& unit) {
  const std::string u = volume::normalize_unit(unit);
  if (u == "µm") return "micrometer";
  if (u == "nm") return "nanometer";
  if (u == "mm") return "millimeter";
  if (u == "cm") return "centimeter";
  if (u == "m") return "meter";
  if (u == "inch") return "inch";
  return "";
}

ConvertReport convert_to_ome_zarr(const std::string& in, const std::string& out,
                                  const ConvertOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const auto reader =
      options.raw ? volume::open_raw_planes(in, *options.raw) : volume::open_planes(in);
  ConvertReport report;
  report.input = reader->info();
  VolumeInfo& info = report.input;
  report.notes = info.notes;
  if (options.spacing) {
    for (int a = 0; a < 3; ++a)
      if (!((*options.spacing)[a] > 0) || !std::isfinite((*options.spacing)[a]))
        throw field_error("spacing", std::string("the spacing along ") + "xyz"[a] +
                                         " must be positive and finite");
    info.spacing = *options.spacing;
  }
  std::string unit = info.unit;
  if (options.unit) {
    unit = *options.unit;
    if (!unit.empty() && ngff_unit(unit).empty())
      throw field_error("unit", "'" + volume::printable(unit) +
                                    "' is not a length unit (nm, µm or micrometer, mm, cm, m, "
                                    "inch)");
    info.unit = volume::normalize_unit(unit);
  } else if (!unit.empty() && ngff_unit(unit).empty()) {
    report.notes.push_back("the unit '" + unit + "' has no NGFF name: the axes have no unit");
  }

  zarr::PyramidSpec spec;
  spec.dims = info.dims;
  spec.spacing = info.spacing;
  spec.unit = ngff_unit(unit);
  spec.type = volume::zarr_type(reader->type());
  spec.channels = info.channels;
  spec.times = info.times;
  spec.codec = options.codec;
  spec.top = options.top;
  spec.threads = options.threads;
  if (options.chunk != 0) spec.chunk = {options.chunk, options.chunk, options.chunk};
  spec.name = std::filesystem::path(in).filename().string();
  for (const auto& rgb : info.channel_colors) {
    zarr::Channel c;
    c.has_color = true;
    c.color = rgb;
    spec.channel_info.push_back(c);
  }
  zarr::PyramidWriter writer(out, spec);

  const std::size_t plane_bytes = static_cast<std::size_t>(info.dims[0] * info.dims[1]) *
                                  volume::file_type_size(reader->type());
  std::vector<std::vector<std::byte>> planes(static_cast<std::size_t>(info.channels),
                                             std::vector<std::byte>(plane_bytes));
  std::vector<std::span<std::byte>> views(planes.begin(), planes.end());
  ConvertProgress progress;
  progress.total = info.dims[2] * info.times;
  for (int t = 0; t < info.times; ++t)
    for (std::int64_t z = 0; z < info.dims[2]; ++z) {
      reader->read_plane(t, z, views);
      for (int c = 0; c < info.channels; ++c)
        writer.write_plane(t, c, z, planes[static_cast<std::size_t>(c)]);
      ++progress.planes;
      progress.bytes += plane_bytes * planes.size();
      if (options.progress) {
        progress.seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        options.progress(progress);
      }
    }
  writer.finish();
  report.levels = writer.levels();
  report.stats = writer.stats();
  report.bytes_read = progress.bytes;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace ivie
