// Image comparison: RMSE, PSNR, SSIM and the largest difference between two images, in 8-bit
// and in linear floating point. Depends on: renderer/core (Image, ImageF, errors).
#pragma once
#include "renderer/core/image.h"

namespace ivie::metrics {

// Every metric compares the R, G and B channels (alpha is not part of a rendered picture) of two
// images of the same size; a size mismatch is a UserError.

// Root-mean-square difference in 8-bit steps.
double rmse(const Image& a, const Image& b);
// Peak signal-to-noise ratio in dB with peak 255; +infinity for identical images.
double psnr(const Image& a, const Image& b);
// The largest difference of any channel of any pixel, in 8-bit steps.
int max_abs_error(const Image& a, const Image& b);
// Mean structural similarity (Wang et al. 2004) of the luminances Y = 0.299R + 0.587G + 0.114B,
// Gaussian 11x11 window with sigma 1.5, K1 = 0.01, K2 = 0.03, L = 255, over the windows that fit
// inside the image (an image smaller than 11 pixels uses the largest odd window that fits).
double ssim(const Image& a, const Image& b);

// Root-mean-square difference of linear values (1 = full scale).
double rmse(const ImageF& a, const ImageF& b);
// PSNR in dB with peak 1; +infinity for identical images.
double psnr(const ImageF& a, const ImageF& b);
// The largest difference of any channel of any pixel.
double max_abs_error(const ImageF& a, const ImageF& b);

// A difference picture for eyes: |a - b| per channel times `gain`, clamped to 255, alpha 255.
Image difference_image(const Image& a, const Image& b, double gain = 8.0);

}  // namespace ivie::metrics
