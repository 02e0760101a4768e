// Image comparison metrics. Depends on: renderer/core.
#include "renderer/metrics/metrics.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "renderer/core/errors.h"

namespace ivie::metrics {

namespace {

template <class Img>
void check_same_size(const Img& a, const Img& b) {
  if (a.width != b.width || a.height != b.height)
    throw UserError("size_mismatch", "image",
                    "images differ in size: " + std::to_string(a.width) + "x" + std::to_string(a.height) +
                        " and " + std::to_string(b.width) + "x" + std::to_string(b.height));
}

// Sum of squared RGB differences and the largest one, over both images' pixels.
template <class Img>
std::pair<double, double> squared_and_max(const Img& a, const Img& b) {
  check_same_size(a, b);
  double sum = 0, worst = 0;
  for (std::size_t i = 0; i < a.rgba.size(); i += 4) {
    for (std::size_t k = 0; k < 3; ++k) {
      const double d = static_cast<double>(a.rgba[i + k]) - static_cast<double>(b.rgba[i + k]);
      sum += d * d;
      worst = std::max(worst, std::abs(d));
    }
  }
  return {sum, worst};
}

template <class Img>
double rmse_of(const Img& a, const Img& b) {
  const auto n = static_cast<double>(a.width) * a.height * 3;
  return n > 0 ? std::sqrt(squared_and_max(a, b).first / n) : 0.0;
}

double psnr_of(double rmse, double peak) {
  return rmse > 0 ? 20.0 * std::log10(peak / rmse) : HUGE_VAL;
}

std::vector<double> luminance(const Image& im) {
  std::vector<double> y(static_cast<std::size_t>(im.width) * im.height);
  for (std::size_t i = 0; i < y.size(); ++i) {
    const std::uint8_t* p = im.rgba.data() + i * 4;
    y[i] = 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
  }
  return y;
}

// Separable weighted sums of `v` over every window of width 2r+1 that fits: a (w-2r) x (h-2r) map.
std::vector<double> filter_valid(const std::vector<double>& v, int w, int h, const std::vector<double>& k) {
  const int r = static_cast<int>(k.size() / 2);
  const int ow = w - 2 * r, oh = h - 2 * r;
  std::vector<double> rows(static_cast<std::size_t>(ow) * h), out(static_cast<std::size_t>(ow) * oh);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < ow; ++x) {
      double s = 0;
      for (int i = 0; i <= 2 * r; ++i) s += k[static_cast<std::size_t>(i)] * v[static_cast<std::size_t>(y) * w + x + i];
      rows[static_cast<std::size_t>(y) * ow + x] = s;
    }
  for (int y = 0; y < oh; ++y)
    for (int x = 0; x < ow; ++x) {
      double s = 0;
      for (int i = 0; i <= 2 * r; ++i) s += k[static_cast<std::size_t>(i)] * rows[static_cast<std::size_t>(y + i) * ow + x];
      out[static_cast<std::size_t>(y) * ow + x] = s;
    }
  return out;
}

}  // namespace

double rmse(const Image& a, const Image& b) { return rmse_of(a, b); }
double psnr(const Image& a, const Image& b) { return psnr_of(rmse(a, b), 255.0); }
int max_abs_error(const Image& a, const Image& b) {
  return static_cast<int>(squared_and_max(a, b).second);
}

double rmse(const ImageF& a, const ImageF& b) { return rmse_of(a, b); }
double psnr(const ImageF& a, const ImageF& b) { return psnr_of(rmse(a, b), 1.0); }
double max_abs_error(const ImageF& a, const ImageF& b) { return squared_and_max(a, b).second; }

double ssim(const Image& a, const Image& b) {
  check_same_size(a, b);
  const int w = a.width, h = a.height;
  if (w == 0 || h == 0) return 1.0;
  const int r = std::min(5, (std::min(w, h) - 1) / 2);
  std::vector<double> k(static_cast<std::size_t>(2 * r + 1));
  double ksum = 0;
  for (int i = -r; i <= r; ++i) ksum += k[static_cast<std::size_t>(i + r)] = std::exp(-0.5 * i * i / (1.5 * 1.5));
  for (double& x : k) x /= ksum;

  const std::vector<double> x = luminance(a), y = luminance(b);
  std::vector<double> xx(x.size()), yy(x.size()), xy(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    xx[i] = x[i] * x[i];
    yy[i] = y[i] * y[i];
    xy[i] = x[i] * y[i];
  }
  const auto mx = filter_valid(x, w, h, k), my = filter_valid(y, w, h, k);
  const auto sxx = filter_valid(xx, w, h, k), syy = filter_valid(yy, w, h, k), sxy = filter_valid(xy, w, h, k);
  const double c1 = (0.01 * 255) * (0.01 * 255), c2 = (0.03 * 255) * (0.03 * 255);
  double total = 0;
  for (std::size_t i = 0; i < mx.size(); ++i) {
    const double vx = sxx[i] - mx[i] * mx[i], vy = syy[i] - my[i] * my[i], cxy = sxy[i] - mx[i] * my[i];
    total += ((2 * mx[i] * my[i] + c1) * (2 * cxy + c2)) /
             ((mx[i] * mx[i] + my[i] * my[i] + c1) * (vx + vy + c2));
  }
  return total / static_cast<double>(mx.size());
}

Image difference_image(const Image& a, const Image& b, double gain) {
  check_same_size(a, b);
  Image out(a.width, a.height);
  for (std::size_t i = 0; i < a.rgba.size(); i += 4) {
    for (std::size_t k = 0; k < 3; ++k) {
      const double d = std::abs(static_cast<double>(a.rgba[i + k]) - static_cast<double>(b.rgba[i + k]));
      out.rgba[i + k] = static_cast<std::uint8_t>(std::min(255.0, std::round(d * gain)));
    }
    out.rgba[i + 3] = 255;
  }
  return out;
}

}  // namespace ivie::metrics
