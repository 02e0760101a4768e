// libFuzzer target: the OME-Zarr reader (group and array metadata of Zarr v2 and v3, the codecs,
// the sharding index) through probe_volume and load_volume. Depends on: renderer/volume,
// renderer/zarr, fuzz/fuzz_volume.h.
#include <filesystem>
#include <string_view>

#include "fuzz/fuzz_volume.h"

// The input: one byte choosing Zarr v2 (even) or v3 (odd), then up to three parts split at
// "\n--\n": the group's metadata, level "0"'s array metadata, and the chunk (or shard) at the
// origin, written under every key a zyx or czyx array of either separator reads first.
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ivie;
  namespace fs = std::filesystem;
  if (size < 1) return 0;
  const bool v3 = data[0] & 1;
  std::string_view rest(reinterpret_cast<const char*>(data + 1), size - 1);
  std::string_view parts[3];
  for (int i = 0; i < 3; ++i) {
    const auto cut = i < 2 ? rest.find("\n--\n") : std::string_view::npos;
    parts[i] = rest.substr(0, cut);
    rest = cut == std::string_view::npos ? std::string_view() : rest.substr(cut + 4);
  }
  const fs::path store = fuzz::scratch() / "s.zarr";
  fs::remove_all(store);
  fs::create_directories(store / "0");
  auto put = [&](const fs::path& rel, std::string_view bytes) {
    fs::create_directories((store / rel).parent_path());
    fuzz::write_file(fs::relative(store / rel, fuzz::scratch()).string(),
                     reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  };
  if (v3) {
    put("zarr.json", parts[0]);
    put("0/zarr.json", parts[1]);
    for (const char* key : {"0/c/0/0/0", "0/c.0.0.0", "0/0.0.0", "0/c.0.0.0.0", "0/0.0.0.0"})
      put(key, parts[2]);
  } else {
    put(".zattrs", parts[0]);
    put("0/.zarray", parts[1]);
    for (const char* key : {"0/0.0.0", "0/0/0/0", "0/0.0.0.0"}) put(key, parts[2]);
  }
  fuzz::check_probe(store.string());
  fuzz::check_load([&] { return load_volume(store.string(), LoadOptions{fuzz::kFuzzBudget}); });
  return 0;
}
