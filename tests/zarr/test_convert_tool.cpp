// The ivie-convert program: a conversion with progress and a summary on stderr, and one clear
// line (exit status 2) for each mistake a user can make. Depends on: the ivie-convert executable,
// renderer/zarr (reads the result), tests/zarr/stores.h, GoogleTest.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include "renderer/zarr/zarr.h"
#include "tests/zarr/stores.h"

namespace ivie {
namespace {

namespace fs = std::filesystem;

class ZarrConvertTool : public test::ZarrDir {
 protected:
  // Runs ivie-convert with `args`; returns its exit status, its stderr in `err`.
  int convert(const std::string& args, std::string& err) {
    const std::string cmd = std::string(IVIE_CONVERT_EXE) + " " + args + " 2> " + path("err.txt");
    const int rc = std::system(cmd.c_str());
    err = test::slurp(path("err.txt"));
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  // A raw uint16 stack of 40 x 30 x 20 with a ramp along x.
  std::string raw() {
    std::vector<std::uint16_t> v;
    for (int z = 0; z < 20; ++z)
      for (int y = 0; y < 30; ++y)
        for (int x = 0; x < 40; ++x) v.push_back(static_cast<std::uint16_t>(x * 100 + y + z));
    test::write_bytes(path("in.raw"), test::as_bytes(v));
    return path("in.raw");
  }
  static bool has(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
  }
};

TEST_F(ZarrConvertTool, ConvertsARawFileWithProgress) {
  std::string err;
  const std::string out = path("out.ome.zarr");
  ASSERT_EQ(convert(raw() + " " + out +
                        " --dims 40,30,20 --type uint16 --spacing 0.2,0.2,0.6 --unit um "
                        "--chunk 16 --codec blosc",
                    err),
            0)
      << err;
  EXPECT_TRUE(has(err, "100% (20 of 20 planes")) << err;
  EXPECT_TRUE(has(err, "1 level(s) 40x30x20; chunks 16x16x16")) << err;
  EXPECT_TRUE(has(err, "MB/s")) << err;
  const auto s = zarr::Store::open(out);
  EXPECT_EQ(s.info().unit, "micrometer");
  EXPECT_EQ(s.info().levels[0].spacing, (std::array<double, 3>{0.2, 0.2, 0.6}));
  std::vector<std::byte> one(2);
  s.read_region(0, 0, 0, {{39, 29, 19}, {40, 30, 20}}, one);
  std::uint16_t v = 0;
  std::memcpy(&v, one.data(), 2);
  EXPECT_EQ(v, 39 * 100 + 29 + 19);
  // --quiet: nothing on stderr.
  ASSERT_EQ(convert(raw() + " " + path("q.zarr") + " --dims 40,30,20 --type uint16 --quiet", err),
            0);
  EXPECT_EQ(err, "");
}

TEST_F(ZarrConvertTool, UserErrorsAreOneClearLine) {
  std::string err;
  const std::string in = raw();
  struct Case {
    std::string args, says;
  };
  const std::vector<Case> cases = {
      {"", "needs an input and an output, 0 given"},
      {in, "needs an input and an output, 1 given"},
      {path("missing.tif") + " " + path("o.zarr"), "no such file"},
      {in + " " + path("o.zarr"), "a raw input needs --dims X,Y,Z and --type"},
      {in + " " + path("o.zarr") + " --dims 40,30", "not three numbers"},
      {in + " " + path("o.zarr") + " --dims 40,30,20", "needs both --dims X,Y,Z and --type"},
      {in + " " + path("o.zarr") + " --dims 40,30,20 --type int32", "is not uint8, uint16"},
      {in + " " + path("o.zarr") + " --dims 40,30,21 --type uint16", "truncated"},
      {in + " " + path("o.zarr") + " --dims 40,30,20 --type uint16 --codec lz4", "--codec"},
      {in + " " + path("o.zarr") + " --dims 40,30,20 --type uint16 --chunk 0", "--chunk"},
      {in + " " + path("o.zarr") + " --dims 40,30,20 --type uint16 --spacing 1,-1,1", "positive"},
      {in + " " + path("o.zarr") + " --dims 40,30,20 --type uint16 --unit furlong", "length unit"},
      {in + " " + path("o.zarr") + " --frobnicate 1", "unknown option --frobnicate"},
      {in + " " + path("o.zarr") + " --chunk", "--chunk needs a value"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.args);
    EXPECT_EQ(convert(c.args, err), 2);
    EXPECT_TRUE(has(err, "ivie-convert: ") && has(err, c.says)) << err;
    EXPECT_FALSE(fs::exists(path("o.zarr")));
    EXPECT_FALSE(fs::exists(path("o.zarr.partial")));
  }
  // An existing output is refused and left as it was.
  test::put(path("taken.zarr/zarr.json"), "{}");
  EXPECT_EQ(convert(in + " " + path("taken.zarr") + " --dims 40,30,20 --type uint16", err), 2);
  EXPECT_TRUE(has(err, "already exists")) << err;
  EXPECT_EQ(test::slurp(path("taken.zarr/zarr.json")), "{}");
}

}  // namespace
}  // namespace ivie
