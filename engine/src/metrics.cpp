// Image comparison metrics (see metrics.hpp for the definitions).
#include <caustica/metrics.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

namespace caustica {

namespace {

void checkImage(const ImageRGBA& image, const char* what) {
    if (image.width < 0 || image.height < 0 ||
        image.pixels.size() != std::size_t(image.width) * std::size_t(image.height) * 4) {
        throw std::invalid_argument(fmt::format("{} image of {}x{} holds {} floats, not {}", what, image.width,
                                                image.height, image.pixels.size(),
                                                std::size_t(image.width) * std::size_t(image.height) * 4));
    }
}

void checkSameSize(const ImageRGBA& a, const char* aName, const ImageRGBA& b, const char* bName) {
    if (a.width != b.width || a.height != b.height) {
        throw std::invalid_argument(fmt::format("image sizes differ: {} is {}x{}, {} is {}x{}", aName, a.width,
                                                a.height, bName, b.width, b.height));
    }
}

double luminance(const float* p) { return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; }

// Luminance tone-mapped with Y / (1 + Y) into [0, 1]; negative and NaN as 0, +inf as 1.
double toneMappedLuminance(const float* p) {
    double y = luminance(p);
    if (std::isnan(y) || y <= 0.0) return 0.0;
    if (std::isinf(y)) return 1.0;
    return y / (1.0 + y);
}

// Normalised 1D Gaussian taps for offsets -radius..radius.
std::vector<double> gaussianTaps(int radius, double sigma) {
    std::vector<double> taps(2 * radius + 1);
    double sum = 0.0;
    for (int i = -radius; i <= radius; ++i) {
        taps[i + radius] = std::exp(-(double(i) * i) / (2.0 * sigma * sigma));
        sum += taps[i + radius];
    }
    for (double& t : taps) t /= sum;
    return taps;
}

// Separable Gaussian filtering of several planes at once; at the border the taps that fall outside
// are dropped and the rest renormalised. Because the 2D window is the product of the 1D ones, the
// per-pass renormalisation equals renormalising the cut 2D window.
void gaussianFilter(std::vector<std::vector<double>*> planes, int width, int height, const std::vector<double>& taps) {
    const int radius = int(taps.size() / 2);
    std::vector<double> tmp(std::size_t(width) * height);
    for (auto* plane : planes) {
        std::vector<double>& p = *plane;
        for (int y = 0; y < height; ++y) {
            for (int x = 0; x < width; ++x) {
                double sum = 0.0, weight = 0.0;
                for (int k = std::max(-radius, -x); k <= std::min(radius, width - 1 - x); ++k) {
                    sum += taps[k + radius] * p[std::size_t(y) * width + x + k];
                    weight += taps[k + radius];
                }
                tmp[std::size_t(y) * width + x] = sum / weight;
            }
        }
        for (int y = 0; y < height; ++y) {
            for (int x = 0; x < width; ++x) {
                double sum = 0.0, weight = 0.0;
                for (int k = std::max(-radius, -y); k <= std::min(radius, height - 1 - y); ++k) {
                    sum += taps[k + radius] * tmp[std::size_t(y + k) * width + x];
                    weight += taps[k + radius];
                }
                p[std::size_t(y) * width + x] = sum / weight;
            }
        }
    }
}

}  // namespace

ImageMetrics compareImages(const ImageRGBA& test, const ImageRGBA& reference, const ImageRGBA* mask,
                           double epsilon) {
    checkImage(test, "test");
    checkImage(reference, "reference");
    checkSameSize(test, "test", reference, "reference");
    if (mask) {
        checkImage(*mask, "mask");
        checkSameSize(*mask, "mask", reference, "reference");
    }
    const int width = reference.width;
    const int height = reference.height;
    const std::size_t count = std::size_t(width) * std::size_t(height);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();

    std::vector<unsigned char> counted(count, 1);
    if (mask) {
        for (std::size_t i = 0; i < count; ++i) counted[i] = luminance(&mask->pixels[i * 4]) > 0.5 ? 1 : 0;
    }

    ImageMetrics m;
    double sumSquared = 0.0, sumRelative = 0.0, peak = -inf;
    std::size_t finite = 0;
    for (std::size_t i = 0; i < count; ++i) {
        if (!counted[i]) continue;
        ++m.pixels;
        const float* t = &test.pixels[i * 4];
        const float* r = &reference.pixels[i * 4];
        bool allFinite = true;
        for (int c = 0; c < 3; ++c) allFinite = allFinite && std::isfinite(t[c]) && std::isfinite(r[c]);
        if (!allFinite) {
            ++m.nonFinite;
            continue;
        }
        ++finite;
        for (int c = 0; c < 3; ++c) {
            const double d = double(t[c]) - double(r[c]);
            sumSquared += d * d;
            sumRelative += std::abs(d) / (std::abs(double(r[c])) + epsilon);
            peak = std::max(peak, double(r[c]));
        }
    }
    if (finite == 0) {
        m.rmse = m.psnr = m.meanRelError = nan;
    } else {
        const double values = 3.0 * double(finite);
        m.rmse = std::sqrt(sumSquared / values);
        m.meanRelError = sumRelative / values;
        m.psnr = m.rmse == 0.0 ? inf : 20.0 * std::log10(peak / m.rmse);
        if (peak <= 0.0 && m.rmse > 0.0) m.psnr = -inf;
    }

    // SSIM on tone-mapped luminance, dynamic range L = 1.
    if (m.pixels == 0) {
        m.ssim = nan;
        return m;
    }
    constexpr double K1 = 0.01, K2 = 0.03, L = 1.0;
    constexpr double C1 = (K1 * L) * (K1 * L), C2 = (K2 * L) * (K2 * L);
    std::vector<double> mx(count), my(count), xx(count), yy(count), xy(count);
    for (std::size_t i = 0; i < count; ++i) {
        const double x = toneMappedLuminance(&test.pixels[i * 4]);
        const double y = toneMappedLuminance(&reference.pixels[i * 4]);
        mx[i] = x;
        my[i] = y;
        xx[i] = x * x;
        yy[i] = y * y;
        xy[i] = x * y;
    }
    gaussianFilter({&mx, &my, &xx, &yy, &xy}, width, height, gaussianTaps(5, 1.5));
    double sumSsim = 0.0;
    for (std::size_t i = 0; i < count; ++i) {
        if (!counted[i]) continue;
        const double muX = mx[i], muY = my[i];
        // Variances from E[x^2] - mu^2 can come out a hair below 0 by rounding.
        const double varX = std::max(0.0, xx[i] - muX * muX);
        const double varY = std::max(0.0, yy[i] - muY * muY);
        const double covXY = xy[i] - muX * muY;
        sumSsim += ((2.0 * muX * muY + C1) * (2.0 * covXY + C2)) /
                   ((muX * muX + muY * muY + C1) * (varX + varY + C2));
    }
    m.ssim = sumSsim / double(m.pixels);
    return m;
}

ImageRGBA differenceImage(const ImageRGBA& a, const ImageRGBA& b, float scale) {
    checkImage(a, "first");
    checkImage(b, "second");
    checkSameSize(a, "first", b, "second");
    ImageRGBA out(a.width, a.height);
    const std::size_t count = std::size_t(a.width) * std::size_t(a.height);
    for (std::size_t i = 0; i < count; ++i) {
        for (int c = 0; c < 3; ++c) out.pixels[i * 4 + c] = std::abs(a.pixels[i * 4 + c] - b.pixels[i * 4 + c]) * scale;
        out.pixels[i * 4 + 3] = 1.0f;
    }
    return out;
}

}  // namespace caustica
