// Writing a chain's result: a float32 multi-page TIFF (one page per z) whose ImageJ metadata
// carries the spacing and unit, so the volume loader reads it back as it was.
// Depends on: renderer/volume (Field); libtiff in the .cpp.
#pragma once
#include <string>

#include "renderer/volume/volume.h"

namespace ivie::filters {

// Writes `field` (converted to float32 if needed) to `path`; `unit` is the volume's ("µm",
// "mm", "" when unknown). Throws UserError (bad_file) naming the path when it cannot be written.
void write_float_tiff(const Field& field, const std::string& unit, const std::string& path);

}  // namespace ivie::filters
