// The loaders on every file of ../shared/data, checked against the dims, spacing, channel layout
// and value ranges its README lists, and TIFF against NRRD copies sample for sample.
// Depends on: renderer/volume (load.h), GoogleTest; the files under IVIE_SHARED_DATA.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

#include "renderer/core/errors.h"
#include "renderer/volume/load.h"
#include "tests/volume/files.h"

using namespace ivie;

namespace {

std::string data(const std::string& name) { return std::string(IVIE_SHARED_DATA) + "/" + name; }

// The README gives spacings to four significant digits: half a unit of the last one.
constexpr double kReadmeDigits = 0.00005;

// One file's facts from README.md.
struct Expected {
  std::string file;
  Dims dims;
  int channels;
  SampleType type;
  Spacing spacing;
  double spacing_tolerance;
  std::string unit;
  std::vector<std::array<double, 2>> ranges;  // per channel; one entry: the range over all
};

const std::vector<Expected>& expected_files() {
  // NRRD spacings are the exact numbers the .nrrd files carry (tolerance: double printing).
  static const std::vector<Expected> files = {
      {"xyzc_16bit__dna_conf_wf.tif",
       {133, 130, 45},
       2,
       SampleType::uint16,
       {0.5119, 0.5119, 0.4994},
       kReadmeDigits,
       "µm",
       {{0, 61711}, {608, 7480}}},
      {"dna_confocal.nrrd",
       {133, 130, 45},
       1,
       SampleType::uint16,
       {0.5118778700352326, 0.5118778700352326, 0.4994126016284111},
       1e-12,
       "",
       {{0, 61711}}},
      {"dna_widefield.nrrd",
       {133, 130, 45},
       1,
       SampleType::uint16,
       {0.5118778700352326, 0.5118778700352326, 0.4994126016284111},
       1e-12,
       "",
       {{608, 7480}}},
      // z step not stored: the loader assumes the x spacing (docs/volumes.md). The README's
      // 0.2417 is 0.241650 rounded at a tie (the NRRD copy's comment has six decimals): use that.
      {"xyz_nuclear_envelope_drosophila.tif",
       {305, 224, 14},
       1,
       SampleType::uint8,
       {0.241650, 0.241650, 0.241650},
       5e-7,
       "µm",
       {{1, 251}}},
      {"nuclear_envelope_drosophila.nrrd",
       {305, 224, 14},
       1,
       SampleType::uint8,
       {1, 1, 1},
       0,
       "",
       {{1, 251}}},
      {"embryo.nrrd", {256, 256, 256}, 1, SampleType::uint8, {1, 1, 1}, 0, "", {{0, 197}}},
      // int16 with no negative sample: stored as uint16, the same values.
      {"stent.nrrd", {128, 128, 256}, 1, SampleType::uint16, {1, 1, 1}, 0, "", {{0, 2000}}},
      {"xyz_calibrated_16bit__golgi_bfa.tif",
       {147, 137, 25},
       1,
       SampleType::uint16,
       {0.3514, 0.3514, 0.3876},
       kReadmeDigits,
       "µm",
       {{0, 14421}}},
      {"xyzc_16bit__spots.tif",
       {89, 88, 17},
       2,
       SampleType::uint16,
       {0.0941, 0.0941, 0.4},
       kReadmeDigits,
       "µm",
       {{208, 54004}}},
      {"xyz_8bit_calibrated_anisotropic__mri_head.tif",
       {186, 226, 27},
       1,
       SampleType::uint8,
       {0.5, 0.5, 7.0},
       1e-6,
       "mm",
       {}},
  };
  return files;
}

void PrintTo(const Expected& e, std::ostream* os) { *os << e.file; }

class SharedData : public ::testing::TestWithParam<Expected> {};

TEST_P(SharedData, MatchesReadme) {
  const Expected& e = GetParam();
  const std::string path = data(e.file);
  const VolumeInfo info = probe_volume(path);
  const Volume v = load_volume(path);

  EXPECT_EQ(info.name, e.file);
  EXPECT_EQ(v.name, e.file);
  EXPECT_EQ(info.dims, e.dims);
  EXPECT_EQ(v.dims(), e.dims);
  EXPECT_EQ(info.channels, e.channels);
  ASSERT_EQ(v.channel_count(), e.channels);
  EXPECT_EQ(v.type(), e.type);
  EXPECT_EQ(v.unit, e.unit);
  EXPECT_EQ(info.unit, e.unit);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(v.spacing()[a], e.spacing[a], e.spacing_tolerance) << "axis " << a;
    EXPECT_DOUBLE_EQ(info.spacing[a], v.spacing()[a]) << "probe and load disagree, axis " << a;
  }
  for (int c = 0; c < v.channel_count(); ++c) {
    const Field& f = v.channel(c);
    EXPECT_EQ(f.dims, e.dims);
    EXPECT_EQ(f.type, e.type);
    EXPECT_EQ(f.bytes.size(), static_cast<std::size_t>(f.voxel_count()) * sample_size(f.type));
    for (int d = 0; d < c; ++d) EXPECT_NE(v.channels[c], v.channels[d]) << "channels share a field";
  }
  if (e.ranges.size() == static_cast<std::size_t>(e.channels)) {
    for (int c = 0; c < e.channels; ++c) {
      EXPECT_EQ(v.channel(c).range[0], e.ranges[c][0]) << "channel " << c;
      EXPECT_EQ(v.channel(c).range[1], e.ranges[c][1]) << "channel " << c;
    }
  } else if (e.ranges.size() == 1) {
    double lo = 1e300, hi = -1e300;
    for (int c = 0; c < e.channels; ++c) {
      lo = std::min(lo, v.channel(c).range[0]);
      hi = std::max(hi, v.channel(c).range[1]);
    }
    EXPECT_EQ(lo, e.ranges[0][0]);
    EXPECT_EQ(hi, e.ranges[0][1]);
  }
  // The range finish_field() stored is the samples' real min and max (brute force).
  const Field& f0 = v.channel(0);
  double lo = 1e300, hi = -1e300;
  for (std::int64_t k = 0; k < e.dims[2]; k += 3)
    for (std::int64_t j = 0; j < e.dims[1]; ++j)
      for (std::int64_t i = 0; i < e.dims[0]; ++i) {
        lo = std::min(lo, f0.at(i, j, k));
        hi = std::max(hi, f0.at(i, j, k));
      }
  EXPECT_LE(f0.range[0], lo);
  EXPECT_GE(f0.range[1], hi);
}

INSTANTIATE_TEST_SUITE_P(Readme, SharedData, ::testing::ValuesIn(expected_files()),
                         [](const auto& p) {
                           std::string n = p.param.file;
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

// Every channel of `tiff_channel` equals the NRRD copy sample for sample (libtiff's big-endian
// decoding against our little-endian raw reader: two independent paths).
void expect_same_samples(const Field& a, const Field& b) {
  ASSERT_EQ(a.dims, b.dims);
  ASSERT_EQ(a.type, b.type);
  ASSERT_EQ(a.bytes.size(), b.bytes.size());
  EXPECT_EQ(std::memcmp(a.bytes.data(), b.bytes.data(), a.bytes.size()), 0);
}

TEST(SharedData, DnaTiffChannelsEqualTheNrrdCopies) {
  // The file interleaves z and c (c1 z1, c2 z1, c1 z2, ...): a wrong order mixes the two.
  const Volume tif = load_volume(data("xyzc_16bit__dna_conf_wf.tif"));
  expect_same_samples(tif.channel(0), load_volume(data("dna_confocal.nrrd")).channel(0));
  expect_same_samples(tif.channel(1), load_volume(data("dna_widefield.nrrd")).channel(0));
}

TEST(SharedData, NuclearEnvelopeTiffEqualsTheNrrdCopy) {
  expect_same_samples(load_volume(data("xyz_nuclear_envelope_drosophila.tif")).channel(0),
                      load_volume(data("nuclear_envelope_drosophila.nrrd")).channel(0));
}

TEST(SharedData, MissingSpacingIsNoted) {
  auto has_note = [](const std::vector<std::string>& notes, const std::string& word) {
    return std::any_of(notes.begin(), notes.end(),
                       [&](const std::string& n) { return n.find(word) != std::string::npos; });
  };
  EXPECT_TRUE(has_note(probe_volume(data("stent.nrrd")).notes, "spacing not stored"));
  EXPECT_TRUE(
      has_note(load_volume(data("nuclear_envelope_drosophila.nrrd")).notes, "spacing not stored"));
  EXPECT_TRUE(has_note(load_volume(data("xyz_nuclear_envelope_drosophila.tif")).notes,
                       "z spacing not stored"));
  EXPECT_FALSE(
      has_note(load_volume(data("xyz_calibrated_16bit__golgi_bfa.tif")).notes, "not stored"));
}

TEST(SharedData, StentSignedSamplesKeepTheirValues) {
  // The raw int16 words, read independently, equal the loaded uint16 values.
  const Volume v = load_volume(data("stent.nrrd"));
  const std::string bytes = test::read_bytes(data("stent.nrrd"));
  const std::size_t n = 128 * 128 * 256;
  ASSERT_GE(bytes.size(), n * 2);
  std::vector<std::int16_t> raw(n);
  std::memcpy(raw.data(), bytes.data() + bytes.size() - n * 2, n * 2);  // the data ends the file
  const auto s = v.channel(0).samples<std::uint16_t>();
  for (std::size_t i = 0; i < n; i += 97)
    ASSERT_EQ(static_cast<int>(s[i]), raw[i]) << "sample " << i;
  EXPECT_EQ(probe_volume(data("stent.nrrd")).file_type, "int16");
}

TEST(SharedData, UnsupportedFormatsAreClearErrors) {
  for (const char* name : {"embryo.slc", "stent.npz"}) {
    const std::string msg = test::caught([&] { load_volume(data(name)); }).message;
    EXPECT_NE(msg.find(data(name)), std::string::npos) << msg;
    EXPECT_NE(msg.find("unsupported format"), std::string::npos) << msg;
    EXPECT_EQ(test::caught([&] { probe_volume(data(name)); }).code, "bad_file");
  }
}

}  // namespace
