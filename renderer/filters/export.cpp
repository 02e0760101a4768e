// float32 TIFF writer with ImageJ hyperstack metadata. Depends on: libtiff, renderer/core (errors),
// renderer/filters (evaluator: to_float).
#include "renderer/filters/export.h"

#include <tiffio.h>

#include <memory>
#include <sstream>

#include "renderer/core/errors.h"
#include "renderer/filters/evaluator.h"

namespace ivie::filters {

void write_float_tiff(const Field& field, const std::string& unit, const std::string& path) {
  const auto f = to_float(std::shared_ptr<const Field>(&field, [](const Field*) {}));
  std::unique_ptr<TIFF, void (*)(TIFF*)> t(TIFFOpen(path.c_str(), "w8"), [](TIFF* p) {
    if (p) TIFFClose(p);
  });
  if (!t) throw file_error(path, "cannot be opened for writing");
  const auto [nx, ny, nz] = f->dims;
  // ImageJ reads z spacing and unit from its description; x/y from the resolution tags.
  std::ostringstream desc;
  desc.precision(17);
  desc << "ImageJ=1.54f\nimages=" << nz << "\nslices=" << nz << "\n";
  if (!unit.empty()) desc << "unit=" << (unit == "µm" ? "micron" : unit) << "\n";
  desc << "spacing=" << f->spacing[2] << "\nloop=false\nmin=" << f->range[0] << "\nmax=" << f->range[1] << "\n";
  const std::string description = desc.str();
  const auto slice = static_cast<std::size_t>(nx * ny);
  for (std::int64_t z = 0; z < nz; ++z) {
    TIFF* p = t.get();
    TIFFSetField(p, TIFFTAG_IMAGEWIDTH, static_cast<std::uint32_t>(nx));
    TIFFSetField(p, TIFFTAG_IMAGELENGTH, static_cast<std::uint32_t>(ny));
    TIFFSetField(p, TIFFTAG_BITSPERSAMPLE, 32);
    TIFFSetField(p, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_IEEEFP);
    TIFFSetField(p, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(p, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(p, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(p, TIFFTAG_ROWSPERSTRIP, static_cast<std::uint32_t>(ny));
    TIFFSetField(p, TIFFTAG_RESOLUTIONUNIT, RESUNIT_NONE);
    TIFFSetField(p, TIFFTAG_XRESOLUTION, static_cast<float>(1.0 / f->spacing[0]));
    TIFFSetField(p, TIFFTAG_YRESOLUTION, static_cast<float>(1.0 / f->spacing[1]));
    if (z == 0) TIFFSetField(p, TIFFTAG_IMAGEDESCRIPTION, description.c_str());
    auto* data = const_cast<float*>(f->samples<float>().data() + static_cast<std::size_t>(z) * slice);
    if (TIFFWriteEncodedStrip(p, 0, data, static_cast<tmsize_t>(slice * sizeof(float))) < 0 || !TIFFWriteDirectory(p))
      throw file_error(path, "write failed (disk full?)");
  }
}

}  // namespace ivie::filters
