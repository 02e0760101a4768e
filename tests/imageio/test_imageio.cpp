// Tests of PNG and JPEG encoding and decoding and of image files.
// Depends on: renderer/imageio, renderer/metrics, GoogleTest.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "renderer/core/errors.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"

using namespace ivie;
using namespace ivie::imageio;

namespace {

// Smooth colour gradients and a soft blob: typical of a render, so JPEG quality numbers mean something.
Image test_picture(int w, int h) {
  Image im(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = im.pixel(x, y);
      const double r = std::hypot(x - w / 2.0, y - h / 2.0);
      p[0] = static_cast<std::uint8_t>(255 * x / (w - 1));
      p[1] = static_cast<std::uint8_t>(255 * y / (h - 1));
      p[2] = static_cast<std::uint8_t>(40 + 180 * std::exp(-r * r / (w * w / 16.0)));
      p[3] = 255;
    }
  return im;
}

std::filesystem::path temp_dir() {
  auto d = std::filesystem::temp_directory_path() / ("ivie_imageio_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}

}  // namespace

TEST(ImageIo, PngRoundTripIsExact) {
  Image im = test_picture(37, 21);  // odd sizes: no row padding assumptions
  im.pixel(3, 4)[3] = 17;           // PNG keeps alpha too
  const auto png = encode_png(im);
  ASSERT_GE(png.size(), 8u);
  EXPECT_EQ(png[1], 'P');
  EXPECT_EQ(png[2], 'N');
  EXPECT_EQ(png[3], 'G');
  EXPECT_EQ(decode_png(png), im);
}

TEST(ImageIo, JpegRoundTripIsClose) {
  const Image im = test_picture(64, 48);
  for (auto s : {ChromaSubsampling::s444, ChromaSubsampling::s422, ChromaSubsampling::s420}) {
    const auto jpg = encode_jpeg(im, 95, s);
    ASSERT_GE(jpg.size(), 2u);
    EXPECT_EQ(jpg[0], 0xFF);
    EXPECT_EQ(jpg[1], 0xD8);
    const Image back = decode_jpeg(jpg);
    ASSERT_EQ(back.width, 64);
    ASSERT_EQ(back.height, 48);
    // Quality 95 on a smooth picture measures 47-49 dB (4:2:0 to 4:4:4); 40 leaves margin for
    // another libjpeg-turbo's rounding, while a channel swap or a wrong pitch (the RGBX input)
    // gives under 15 dB.
    EXPECT_GT(metrics::psnr(back, im), 40.0);
    for (std::size_t i = 3; i < back.rgba.size(); i += 4) ASSERT_EQ(back.rgba[i], 255);
  }
  // Lower quality makes smaller files.
  EXPECT_LT(encode_jpeg(im, 30).size(), encode_jpeg(im, 95).size());
}

TEST(ImageIo, JpegGrayHasEqualChannels) {
  const Image back = decode_jpeg(encode_jpeg(test_picture(32, 32), 90, ChromaSubsampling::gray));
  for (std::size_t i = 0; i < back.rgba.size(); i += 4) {
    ASSERT_EQ(back.rgba[i], back.rgba[i + 1]);
    ASSERT_EQ(back.rgba[i], back.rgba[i + 2]);
  }
}

TEST(ImageIo, BadStreamsAreUserErrors) {
  const std::vector<std::uint8_t> junk = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_THROW(decode_png(junk), UserError);
  EXPECT_THROW(decode_jpeg(junk), UserError);
  auto png = encode_png(test_picture(16, 16));
  png.resize(png.size() / 2);
  EXPECT_THROW(decode_png(png), UserError);
  auto jpg = encode_jpeg(test_picture(16, 16), 90);
  jpg.resize(20);
  EXPECT_THROW(decode_jpeg(jpg), UserError);
  EXPECT_THROW(encode_jpeg(test_picture(8, 8), 0), UserError);
  EXPECT_THROW(parse_subsampling("411"), UserError);
  EXPECT_EQ(parse_subsampling("444"), ChromaSubsampling::s444);
}

TEST(ImageIo, FilesByExtension) {
  const auto dir = temp_dir();
  const Image im = test_picture(64, 48);
  write_image((dir / "a.png").string(), im);
  EXPECT_EQ(read_image((dir / "a.png").string()), im);
  write_image((dir / "b.JPG").string(), im, 90);
  EXPECT_GT(metrics::psnr(read_image((dir / "b.JPG").string()), im), 40.0);  // as above
  {
    std::ifstream f(dir / "b.JPG", std::ios::binary);
    EXPECT_EQ(f.get(), 0xFF);  // really a JPEG, not a PNG under a .jpg name
  }
  EXPECT_THROW(write_image((dir / "c.bmp").string(), im), UserError);
  EXPECT_THROW(write_image((dir / "no/such/dir/d.png").string(), im), UserError);
  EXPECT_THROW(read_image((dir / "missing.png").string()), UserError);
  try {
    read_image((dir / "missing.png").string());
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.png"), std::string::npos);  // names the file
  }
  std::filesystem::remove_all(dir);
}
