// The embedded demo volume: a synthetic two-channel fluorescence image of a cell, made at start-up
// so IVIE runs without any file. Depends on: renderer/volume/volume.h.
#pragma once
#include <cstdint>

#include "renderer/volume/volume.h"

namespace ivie {

// Shape and acquisition of the demo volume. The default is about 3.5 MB and takes well under
// 0.3 s to make.
struct DemoOptions {
  Dims dims{192, 192, 48};
  Spacing spacing{0.2, 0.2, 0.5};  // µm: coarser along z, as in a widefield or confocal stack
  double bleach_length = 20.0;     // µm: the signal fades as exp(-z / bleach_length)
  std::uint64_t seed = 1;
  bool noise = true;  // false: the expected image (no shot or read noise), for exact tests
};

// A cell (name "demo", unit "µm", uint16): channel 0 a DNA stain (bright nucleus with chromatin
// texture and two nucleoli, dim cytoplasm), channel 1 microtubules curving out from a centrosome
// beside the nucleus. Shot noise, camera offset and read noise; photobleaching along z. The same
// options give the same samples.
Volume make_demo_volume(const DemoOptions& options = {});

}  // namespace ivie
