// libFuzzer target: the headerless raw loader. The first 8 bytes choose the layout (dims 1..64,
// type, byte order, channels 1..4, header bytes), the rest is the file.
// Depends on: renderer/volume, fuzz/fuzz_volume.h.
#include "fuzz/fuzz_volume.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ivie;
  if (size < 8) return 0;
  RawSpec spec;
  spec.dims = {data[0] % 64 + 1, data[1] % 64 + 1, data[2] % 64 + 1};
  spec.type = static_cast<SampleType>(data[3] % 3);
  spec.big_endian = data[4] & 1;
  spec.channels = data[5] % 4 + 1;
  spec.header_bytes = data[6];
  // A spacing of 0.5 (or a non-positive one, which load_raw must refuse) on every axis.
  spec.spacing = {data[7] & 1 ? -1.0 : 0.5, 0.5, 0.5};
  const std::string path = fuzz::write_file("f.raw", data + 8, size - 8);
  fuzz::check_load([&] { return load_raw(path, spec, LoadOptions{fuzz::kFuzzBudget}); });
  return 0;
}
