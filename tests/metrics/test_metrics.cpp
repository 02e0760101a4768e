// Tests of the image metrics against closed forms and a brute-force SSIM.
// Depends on: renderer/metrics, GoogleTest.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "renderer/core/errors.h"
#include "renderer/metrics/metrics.h"

using namespace ivie;

namespace {

Image noise_image(int w, int h, std::uint32_t seed) {
  std::mt19937 rng(seed);
  Image im(w, h);
  for (std::size_t i = 0; i < im.rgba.size(); ++i) im.rgba[i] = i % 4 == 3 ? 255 : static_cast<std::uint8_t>(rng() % 256);
  return im;
}

// SSIM straight from its definition: every 11x11 window that fits, Gaussian weights, no separability.
double ssim_brute(const Image& a, const Image& b) {
  auto lum = [](const Image& im, int x, int y) {
    const std::uint8_t* p = im.pixel(x, y);
    return 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
  };
  double wsum = 0, total = 0;
  for (int i = -5; i <= 5; ++i)
    for (int j = -5; j <= 5; ++j) wsum += std::exp(-(i * i + j * j) / (2 * 1.5 * 1.5));
  int count = 0;
  for (int cy = 5; cy + 5 < a.height; ++cy)
    for (int cx = 5; cx + 5 < a.width; ++cx) {
      double mx = 0, my = 0, xx = 0, yy = 0, xy = 0;
      for (int j = -5; j <= 5; ++j)
        for (int i = -5; i <= 5; ++i) {
          const double w = std::exp(-(i * i + j * j) / (2 * 1.5 * 1.5)) / wsum;
          const double x = lum(a, cx + i, cy + j), y = lum(b, cx + i, cy + j);
          mx += w * x, my += w * y, xx += w * x * x, yy += w * y * y, xy += w * x * y;
        }
      const double c1 = 6.5025, c2 = 58.5225;
      total += (2 * mx * my + c1) * (2 * (xy - mx * my) + c2) /
               ((mx * mx + my * my + c1) * (xx - mx * mx + yy - my * my + c2));
      ++count;
    }
  return total / count;
}

}  // namespace

TEST(Metrics, ClosedForms) {
  Image a(10, 10), b(10, 10);
  for (std::size_t i = 0; i < a.rgba.size(); ++i) {
    a.rgba[i] = 100;
    b.rgba[i] = i % 4 == 0 ? 106 : 100;  // red off by 6, green and blue equal, alpha ignored
  }
  b.rgba[3] = 0;
  EXPECT_DOUBLE_EQ(metrics::rmse(a, b), 6 / std::sqrt(3.0));
  EXPECT_DOUBLE_EQ(metrics::psnr(a, b), 20 * std::log10(255 / (6 / std::sqrt(3.0))));
  EXPECT_EQ(metrics::max_abs_error(a, b), 6);
  EXPECT_EQ(metrics::psnr(a, a), HUGE_VAL);
  EXPECT_EQ(metrics::rmse(a, a), 0.0);
  EXPECT_THROW(metrics::rmse(a, Image(10, 11)), UserError);
}

TEST(Metrics, FloatVariants) {
  ImageF a(4, 3), b(4, 3);
  for (std::size_t i = 0; i < a.rgba.size(); ++i) b.rgba[i] = i % 4 == 3 ? 0.9f : 0.25f;
  EXPECT_NEAR(metrics::rmse(a, b), 0.25, 1e-7);
  EXPECT_NEAR(metrics::psnr(a, b), 20 * std::log10(4.0), 1e-5);
  EXPECT_NEAR(metrics::max_abs_error(a, b), 0.25, 1e-7);
  EXPECT_EQ(metrics::psnr(a, a), HUGE_VAL);
}

TEST(Metrics, SsimMatchesItsDefinition) {
  const Image a = noise_image(31, 23, 1);
  Image b = a;
  for (std::size_t i = 0; i < b.rgba.size(); i += 4) b.rgba[i] = static_cast<std::uint8_t>(b.rgba[i] / 2);
  const Image c = noise_image(31, 23, 2);
  EXPECT_DOUBLE_EQ(metrics::ssim(a, a), 1.0);
  EXPECT_NEAR(metrics::ssim(a, b), ssim_brute(a, b), 1e-9);
  EXPECT_NEAR(metrics::ssim(a, c), ssim_brute(a, c), 1e-9);
  EXPECT_LT(metrics::ssim(a, c), 0.1);  // independent noise is structurally unrelated

  // Two flat images: no variance, so SSIM is the luminance term (2ab + c1) / (a^2 + b^2 + c1).
  Image f(16, 16), g(16, 16);
  std::fill(f.rgba.begin(), f.rgba.end(), 100);
  std::fill(g.rgba.begin(), g.rgba.end(), 140);
  EXPECT_NEAR(metrics::ssim(f, g), (2 * 100.0 * 140 + 6.5025) / (100.0 * 100 + 140.0 * 140 + 6.5025), 1e-9);
  // Smaller than one window: still defined.
  EXPECT_NEAR(metrics::ssim(noise_image(5, 4, 3), noise_image(5, 4, 3)), 1.0, 1e-12);
}

TEST(Metrics, DifferenceImage) {
  Image a(2, 1), b(2, 1);
  a.rgba = {10, 20, 30, 255, 0, 0, 0, 255};
  b.rgba = {12, 20, 0, 255, 0, 0, 0, 0};
  const Image d = metrics::difference_image(a, b, 8.0);
  EXPECT_EQ(d.rgba, (std::vector<std::uint8_t>{16, 0, 240, 255, 0, 0, 0, 255}));
}
