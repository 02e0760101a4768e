// libFuzzer target: the NRRD header and body reader (attached and detached, raw and gzip).
// Depends on: renderer/volume, fuzz/fuzz_volume.h.
#include "fuzz/fuzz_volume.h"

// The input is written twice: as "f.nrrd" (an attached header) and as "d", so a header saying
// "data file: d" reaches the detached reader with bytes the fuzzer chose.
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ivie;
  const std::string path = fuzz::write_file("f.nrrd", data, size);
  fuzz::write_file("d", data, size);
  fuzz::check_probe(path);
  fuzz::check_load([&] { return load_volume(path, LoadOptions{fuzz::kFuzzBudget}); });
  return 0;
}
