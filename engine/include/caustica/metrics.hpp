// Image comparison: error metrics of a rendered image against a reference, and a difference image
// for reports. Everything is computed on linear RGB; alpha is ignored.
#pragma once

#include <cstddef>

#include <caustica/image.hpp>

namespace caustica {

struct ImageMetrics {
    // Root mean square error over the R, G and B values of the counted pixels.
    double rmse = 0.0;
    // 20 log10(peak / rmse), peak = the largest R, G or B value of the reference over the counted
    // pixels. +inf when rmse is 0 (identical images), -inf when the peak is not positive and rmse is not 0.
    double psnr = 0.0;
    // Mean over the R, G and B values of the counted pixels of |t - r| / (|r| + epsilon).
    double meanRelError = 0.0;
    // Mean structural similarity (Wang, Bovik, Sheikh, Simoncelli 2004) of the luminances
    // Y = 0.2126 R + 0.7152 G + 0.0722 B, each tone-mapped to [0, 1) with Y / (1 + Y) (negative Y
    // taken as 0), so the dynamic range L is 1. Gaussian window 11x11, sigma 1.5, K1 = 0.01,
    // K2 = 0.03. Near the border the window is cut to the image and its weights renormalised, so
    // every pixel has a value and images smaller than the window are handled. The mean is taken over
    // the counted pixels; their windows still see the neighbouring uncounted pixels.
    double ssim = 0.0;
    // Pixels that count: all of them, or those whose mask luminance is above 0.5.
    std::size_t pixels = 0;
    // Counted pixels with a NaN or infinite R, G or B value in either image. They are left out of
    // rmse, psnr and meanRelError (which are NaN when no finite pixel is left), and their luminance
    // enters the SSIM as 0 (NaN) or 1 (+inf after tone mapping).
    std::size_t nonFinite = 0;
};

// Compares `test` against `reference`. When `mask` is given, only the pixels whose mask luminance is
// above 0.5 count. Throws std::invalid_argument when the sizes of the images (or the mask) differ.
ImageMetrics compareImages(const ImageRGBA& test, const ImageRGBA& reference, const ImageRGBA* mask = nullptr,
                           double epsilon = 1e-2);

// |a - b| per R, G, B channel, multiplied by `scale` for visibility; alpha is 1.
// Throws std::invalid_argument when the sizes differ.
ImageRGBA differenceImage(const ImageRGBA& a, const ImageRGBA& b, float scale = 1.0f);

}  // namespace caustica
