// libFuzzer target: the TIFF loader through libtiff, ImageJ descriptions and OME-XML included.
// Depends on: renderer/volume, fuzz/fuzz_volume.h.
#include "fuzz/fuzz_volume.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ivie;
  const std::string path = fuzz::write_file("f.tif", data, size);
  fuzz::check_probe(path);
  fuzz::check_load([&] { return load_volume(path, LoadOptions{fuzz::kFuzzBudget}); });
  return 0;
}
