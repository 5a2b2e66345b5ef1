// Image comparison metrics against values worked out by hand and a direct evaluation of the
// SSIM formulas of Wang et al. (2004).
#include <caustica/metrics.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

using caustica::compareImages;
using caustica::differenceImage;
using caustica::ImageMetrics;
using caustica::ImageRGBA;

namespace {

ImageRGBA constant(int w, int h, float r, float g, float b) {
    ImageRGBA image(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float* p = image.at(x, y);
            p[0] = r;
            p[1] = g;
            p[2] = b;
            p[3] = 1.0f;
        }
    return image;
}

// A deterministic textured image with values in [0, 2].
ImageRGBA textured(int w, int h) {
    ImageRGBA image(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            float* p = image.at(x, y);
            p[0] = 1.0f + std::sin(0.7f * x) * std::cos(0.4f * y);
            p[1] = 0.5f + 0.5f * std::sin(0.3f * (x + y));
            p[2] = float((x * 7 + y * 13) % 10) / 10.0f;
            p[3] = 1.0f;
        }
    return image;
}

// Deterministic pseudo-random noise in [-amplitude, amplitude] added to every colour value.
ImageRGBA withNoise(const ImageRGBA& image, float amplitude) {
    ImageRGBA out = image;
    std::uint32_t state = 12345u;
    for (std::size_t i = 0; i < out.pixels.size(); ++i) {
        if (i % 4 == 3) continue;
        state = state * 1664525u + 1013904223u;
        const float u = float(state >> 8) / float(1u << 24);  // [0, 1)
        out.pixels[i] += amplitude * (2.0f * u - 1.0f);
    }
    return out;
}

double toneMappedLuminance(const float* p) {
    double y = 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
    return y <= 0.0 ? 0.0 : y / (1.0 + y);
}

// SSIM at (cx, cy) straight from the paper: an 11x11 circular-symmetric Gaussian window of
// sigma 1.5 normalised to unit sum, eqs. (14)-(16) for the weighted statistics, eq. (13) for SSIM.
double directSsim(const ImageRGBA& a, const ImageRGBA& b, int cx, int cy) {
    const double C1 = 0.01 * 0.01, C2 = 0.03 * 0.03;
    double wsum = 0.0;
    for (int j = -5; j <= 5; ++j)
        for (int i = -5; i <= 5; ++i) wsum += std::exp(-(i * i + j * j) / (2.0 * 1.5 * 1.5));
    double mx = 0.0, my = 0.0;
    for (int j = -5; j <= 5; ++j)
        for (int i = -5; i <= 5; ++i) {
            const double w = std::exp(-(i * i + j * j) / (2.0 * 1.5 * 1.5)) / wsum;
            mx += w * toneMappedLuminance(a.at(cx + i, cy + j));
            my += w * toneMappedLuminance(b.at(cx + i, cy + j));
        }
    double vx = 0.0, vy = 0.0, cxy = 0.0;
    for (int j = -5; j <= 5; ++j)
        for (int i = -5; i <= 5; ++i) {
            const double w = std::exp(-(i * i + j * j) / (2.0 * 1.5 * 1.5)) / wsum;
            const double dx = toneMappedLuminance(a.at(cx + i, cy + j)) - mx;
            const double dy = toneMappedLuminance(b.at(cx + i, cy + j)) - my;
            vx += w * dx * dx;
            vy += w * dy * dy;
            cxy += w * dx * dy;
        }
    return ((2 * mx * my + C1) * (2 * cxy + C2)) / ((mx * mx + my * my + C1) * (vx + vy + C2));
}

}  // namespace

TEST(Metrics, ConstantOffsetGivesThatRmse) {
    ImageRGBA ref = textured(20, 15);
    ImageRGBA test = ref;
    for (std::size_t i = 0; i < test.pixels.size(); ++i)
        if (i % 4 != 3) test.pixels[i] += 0.125f;  // exact in float for these values
    ImageMetrics m = compareImages(test, ref);
    EXPECT_NEAR(m.rmse, 0.125, 1e-6);
    EXPECT_EQ(m.pixels, 300u);
    EXPECT_EQ(m.nonFinite, 0u);

    // A negative offset in only one channel: rmse = sqrt(0.3^2 / 3).
    ImageRGBA test2 = ref;
    for (int y = 0; y < 15; ++y)
        for (int x = 0; x < 20; ++x) test2.at(x, y)[1] -= 0.3f;
    EXPECT_NEAR(compareImages(test2, ref).rmse, 0.3 / std::sqrt(3.0), 1e-6);
}

TEST(Metrics, AlphaIsIgnored) {
    ImageRGBA ref = textured(8, 8);
    ImageRGBA test = ref;
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) test.at(x, y)[3] = 0.0f;
    ImageMetrics m = compareImages(test, ref);
    EXPECT_EQ(m.rmse, 0.0);
    EXPECT_NEAR(m.ssim, 1.0, 1e-12);
}

TEST(Metrics, PsnrOfAKnownCase) {
    // Reference peak 1 (one pixel), everything else 0.5; the test is 0.1 brighter everywhere:
    // rmse 0.1, PSNR = 20 log10(1 / 0.1) = 20 dB.
    ImageRGBA ref = constant(10, 10, 0.5f, 0.5f, 0.5f);
    ref.at(3, 4)[0] = 1.0f;
    ImageRGBA test = ref;
    for (std::size_t i = 0; i < test.pixels.size(); ++i)
        if (i % 4 != 3) test.pixels[i] += 0.1f;
    ImageMetrics m = compareImages(test, ref);
    EXPECT_NEAR(m.rmse, 0.1, 1e-6);
    EXPECT_NEAR(m.psnr, 20.0, 1e-4);

    // The peak comes from the reference: with a peak of 4 the PSNR grows by 20 log10(4).
    ref.at(3, 4)[0] = 4.0f;
    test.at(3, 4)[0] = 4.1f;
    EXPECT_NEAR(compareImages(test, ref).psnr, 20.0 + 20.0 * std::log10(4.0), 1e-4);
}

TEST(Metrics, IdenticalImagesHaveInfinitePsnr) {
    ImageRGBA ref = textured(12, 9);
    ImageMetrics m = compareImages(ref, ref);
    EXPECT_EQ(m.rmse, 0.0);
    EXPECT_EQ(m.meanRelError, 0.0);
    EXPECT_TRUE(std::isinf(m.psnr) && m.psnr > 0);
    EXPECT_NEAR(m.ssim, 1.0, 1e-12);
}

TEST(Metrics, MeanRelativeError) {
    // Two pixels: reference 1 everywhere; test 1.5 in the first pixel, 1 in the second.
    ImageRGBA ref = constant(2, 1, 1.0f, 1.0f, 1.0f);
    ImageRGBA test = ref;
    for (int c = 0; c < 3; ++c) test.at(0, 0)[c] = 1.5f;
    EXPECT_NEAR(compareImages(test, ref, nullptr, 0.0).meanRelError, 0.25, 1e-12);
    EXPECT_NEAR(compareImages(test, ref).meanRelError, 0.5 * 0.5 / 1.01, 1e-9);

    // Epsilon keeps a zero reference finite: |0.02 - 0| / (0 + 0.01) = 2.
    ImageRGBA zero = constant(1, 1, 0.0f, 0.0f, 0.0f);
    ImageRGBA small = constant(1, 1, 0.02f, 0.02f, 0.02f);
    EXPECT_NEAR(compareImages(small, zero).meanRelError, 2.0, 1e-6);
    // Relative to |r|: a negative reference counts by magnitude.
    ImageRGBA neg = constant(1, 1, -2.0f, -2.0f, -2.0f);
    ImageRGBA negTest = constant(1, 1, -1.0f, -1.0f, -1.0f);
    EXPECT_NEAR(compareImages(negTest, neg, nullptr, 0.0).meanRelError, 0.5, 1e-12);
}

TEST(Metrics, SsimOfConstantImagesIsTheLuminanceTerm) {
    // Gray 1 and gray 3 tone-map to 0.5 and 0.75; with no variance SSIM reduces to
    // (2 mx my + C1) / (mx^2 + my^2 + C1).
    ImageRGBA a = constant(16, 16, 1.0f, 1.0f, 1.0f);
    ImageRGBA b = constant(16, 16, 3.0f, 3.0f, 3.0f);
    const double C1 = 1e-4;
    const double expected = (2 * 0.5 * 0.75 + C1) / (0.25 + 0.5625 + C1);
    EXPECT_NEAR(compareImages(a, b).ssim, expected, 1e-9);
    EXPECT_NEAR(compareImages(b, a).ssim, expected, 1e-9);
}

TEST(Metrics, SsimMatchesTheFormulasOfThePaper) {
    // Masked to the pixels whose whole window lies inside, the mean SSIM must equal the direct
    // evaluation of the paper's formulas there.
    const int w = 24, h = 20;
    ImageRGBA ref = textured(w, h);
    ImageRGBA test = withNoise(ref, 0.3f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) test.at(x, y)[1] *= 0.8f;
    ImageRGBA mask = constant(w, h, 0.0f, 0.0f, 0.0f);
    double sum = 0.0;
    int n = 0;
    for (int y = 5; y < h - 5; ++y)
        for (int x = 5; x < w - 5; ++x) {
            float* p = mask.at(x, y);
            p[0] = p[1] = p[2] = 1.0f;
            sum += directSsim(test, ref, x, y);
            ++n;
        }
    ImageMetrics m = compareImages(test, ref, &mask);
    EXPECT_EQ(m.pixels, std::size_t(n));
    EXPECT_LT(sum / n, 0.99);
    EXPECT_NEAR(m.ssim, sum / n, 1e-9);
}

TEST(Metrics, SsimDecreasesWithNoise) {
    ImageRGBA ref = textured(40, 30);
    double previous = compareImages(ref, ref).ssim;
    EXPECT_NEAR(previous, 1.0, 1e-12);
    for (float amplitude : {0.02f, 0.05f, 0.1f, 0.2f, 0.5f}) {
        const double s = compareImages(withNoise(ref, amplitude), ref).ssim;
        EXPECT_LT(s, 1.0) << amplitude;
        EXPECT_LT(s, previous) << amplitude;
        EXPECT_GT(s, -1.0) << amplitude;
        previous = s;
    }
}

TEST(Metrics, SsimHandlesImagesSmallerThanTheWindow) {
    ImageRGBA ref = textured(3, 2);
    ImageMetrics same = compareImages(ref, ref);
    EXPECT_NEAR(same.ssim, 1.0, 1e-12);
    ImageMetrics noisy = compareImages(withNoise(ref, 0.4f), ref);
    EXPECT_TRUE(std::isfinite(noisy.ssim));
    EXPECT_LT(noisy.ssim, 1.0);
}

TEST(Metrics, MaskExcludesPixels) {
    ImageRGBA ref = constant(4, 4, 0.5f, 0.5f, 0.5f);
    ImageRGBA test = ref;
    ImageRGBA mask = constant(4, 4, 1.0f, 1.0f, 1.0f);
    // Column 0 is masked out (black) and carries a large error; column 1 is at luminance 0.4,
    // below the threshold, and carries an error too; column 2 at 0.6 counts.
    for (int y = 0; y < 4; ++y) {
        for (int c = 0; c < 3; ++c) {
            mask.at(0, y)[c] = 0.0f;
            mask.at(1, y)[c] = 0.4f;
            mask.at(2, y)[c] = 0.6f;
        }
        test.at(0, y)[0] = 100.0f;
        test.at(1, y)[2] = std::numeric_limits<float>::quiet_NaN();
    }
    ImageMetrics masked = compareImages(test, ref, &mask);
    EXPECT_EQ(masked.pixels, 8u);
    EXPECT_EQ(masked.nonFinite, 0u);
    EXPECT_EQ(masked.rmse, 0.0);
    EXPECT_EQ(masked.meanRelError, 0.0);

    ImageMetrics all = compareImages(test, ref);
    EXPECT_EQ(all.pixels, 16u);
    EXPECT_EQ(all.nonFinite, 4u);
    EXPECT_GT(all.rmse, 10.0);

    // Only the mask's luminance matters: pure green 0.6 is 0.43 luminance, out; pure green 1 is in.
    ImageRGBA green = constant(4, 4, 0.0f, 0.6f, 0.0f);
    EXPECT_EQ(compareImages(ref, ref, &green).pixels, 0u);
    ImageRGBA green1 = constant(4, 4, 0.0f, 1.0f, 0.0f);
    EXPECT_EQ(compareImages(ref, ref, &green1).pixels, 16u);
}

TEST(Metrics, NonFiniteValuesAreCounted) {
    ImageRGBA ref = constant(5, 2, 0.5f, 0.5f, 0.5f);
    ImageRGBA test = ref;
    test.at(0, 0)[0] = std::numeric_limits<float>::quiet_NaN();
    test.at(1, 0)[1] = std::numeric_limits<float>::quiet_NaN();
    test.at(1, 0)[2] = std::numeric_limits<float>::quiet_NaN();  // same pixel, counted once
    test.at(2, 1)[2] = std::numeric_limits<float>::infinity();
    test.at(3, 1)[3] = std::numeric_limits<float>::quiet_NaN();  // alpha: ignored
    ImageRGBA refWithNaN = ref;
    refWithNaN.at(4, 1)[0] = -std::numeric_limits<float>::infinity();
    test.at(4, 0)[0] = 0.75f;  // the one finite difference

    ImageMetrics m = compareImages(test, refWithNaN);
    EXPECT_EQ(m.pixels, 10u);
    EXPECT_EQ(m.nonFinite, 4u);
    // Over the 6 finite pixels (18 values) one value differs by 0.25.
    EXPECT_NEAR(m.rmse, std::sqrt(0.25 * 0.25 / 18.0), 1e-9);
    EXPECT_NEAR(m.meanRelError, (0.25 / 0.51) / 18.0, 1e-9);
    EXPECT_TRUE(std::isfinite(m.psnr));
    EXPECT_TRUE(std::isfinite(m.ssim));

    ImageRGBA allNaN = constant(2, 2, NAN, NAN, NAN);
    ImageMetrics bad = compareImages(allNaN, constant(2, 2, 1, 1, 1));
    EXPECT_EQ(bad.nonFinite, 4u);
    EXPECT_TRUE(std::isnan(bad.rmse));
    EXPECT_TRUE(std::isnan(bad.psnr));
    EXPECT_TRUE(std::isnan(bad.meanRelError));
}

TEST(Metrics, SizeMismatchThrowsNamingBothSizes) {
    ImageRGBA a(3, 2), b(2, 3);
    try {
        compareImages(a, b);
        FAIL() << "no exception";
    } catch (const std::invalid_argument& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("3x2"), std::string::npos) << what;
        EXPECT_NE(what.find("2x3"), std::string::npos) << what;
    }
    ImageRGBA mask(4, 4);
    EXPECT_THROW(compareImages(a, a, &mask), std::invalid_argument);
    EXPECT_THROW(differenceImage(a, b), std::invalid_argument);
}

TEST(Metrics, DifferenceImage) {
    ImageRGBA a = constant(2, 1, 0.25f, 0.5f, 1.0f);
    ImageRGBA b = constant(2, 1, 0.5f, 0.5f, 0.0f);
    b.at(1, 0)[1] = 0.75f;
    a.at(0, 0)[3] = 0.2f;
    ImageRGBA d = differenceImage(a, b, 4.0f);
    ASSERT_EQ(d.width, 2);
    ASSERT_EQ(d.height, 1);
    EXPECT_FLOAT_EQ(d.at(0, 0)[0], 1.0f);
    EXPECT_FLOAT_EQ(d.at(0, 0)[1], 0.0f);
    EXPECT_FLOAT_EQ(d.at(0, 0)[2], 4.0f);
    EXPECT_FLOAT_EQ(d.at(0, 0)[3], 1.0f);
    EXPECT_FLOAT_EQ(d.at(1, 0)[1], 1.0f);
    EXPECT_FLOAT_EQ(differenceImage(a, b).at(0, 0)[0], 0.25f);
}
