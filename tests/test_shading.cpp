// The shading models of glsl/common/caustica_shading.h: their C++ forms (double precision) against
// known values and properties, and the shaders' forms (float, as scene.glsl includes them) run
// on the device by tests/shaders/shading_probe.comp against the C++ ones over many inputs:
// total internal reflection and the critical angle, grazing and normal incidence, directions
// below the horizon, sharp and broad highlights.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <fmt/format.h>
#include <glm/glm.hpp>

#include <caustica/bindings.hpp>
#include <caustica/vk/commands.hpp>
#include <caustica/vk/pipeline.hpp>
#include <caustica/test_shaders/shading_probe.h>
#include <caustica_shading.h>
#include <caustica_shared.h>

#include "vk_test.hpp"

namespace caustica {
namespace {

using shading::cookTorrance;
using shading::fresnelDielectric;
using shading::ggx;
using shading::receiverBrdfCos;
using shading::schlickZ;
using shading::smithG1;
using test::VulkanTest;

constexpr double kPi = 3.14159265358979323846;

// A unit vector at angle acos(cosTheta) from n, at azimuth phi about it.
glm::dvec3 around(const glm::dvec3& n, double cosTheta, double phi) {
    const glm::dvec3 a = std::abs(n.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
    const glm::dvec3 t = glm::normalize(glm::cross(n, a)), b = glm::cross(n, t);
    const double sinTheta = std::sqrt(std::max(0.0, 1.0 - cosTheta * cosTheta));
    return glm::normalize(cosTheta * n + sinTheta * (std::cos(phi) * t + std::sin(phi) * b));
}

// ---------------------------------------------------------------------------------------------
// The C++ forms against known values

TEST(Shading, FresnelAtNormalIncidenceIsTheSquaredIndexContrast) {
    const double pairs[][2] = {{1.0, 1.5}, {1.5, 1.0}, {1.0, 1.33}, {1.33, 1.5}, {1.0, 2.42}, {2.42, 1.0}};
    for (const auto& p : pairs) {
        const double r0 = (p[0] - p[1]) / (p[0] + p[1]);
        EXPECT_NEAR(fresnelDielectric(1.0, p[0], p[1]), r0 * r0, 1e-15) << p[0] << " -> " << p[1];
    }
    EXPECT_NEAR(fresnelDielectric(1.0, 1.0, 1.5), 0.04, 1e-15);  // the glass of every textbook
}

TEST(Shading, FresnelIsOneAtTotalInternalReflectionAndAtGrazingIncidence) {
    const double n1 = 1.5, n2 = 1.0, cosCritical = std::sqrt(1.0 - (n2 / n1) * (n2 / n1));
    for (double c : {0.0, 1e-6, 0.3, 0.5 * cosCritical, cosCritical * (1.0 - 1e-9)})
        EXPECT_EQ(fresnelDielectric(c, n1, n2), 1.0) << "cos " << c << " is beyond the critical angle";
    // Just inside the critical angle the light passes, and the reflectance tends to 1.
    const double inside = fresnelDielectric(cosCritical * (1.0 + 1e-6), n1, n2);
    EXPECT_LT(inside, 1.0);
    EXPECT_GT(inside, 0.99);
    EXPECT_LT(fresnelDielectric(cosCritical * 1.1, n1, n2), inside);
    // Entering a denser medium there is no critical angle, but grazing light is all reflected.
    for (double n : {1.33, 1.5, 2.42}) {
        EXPECT_DOUBLE_EQ(fresnelDielectric(0.0, 1.0, n), 1.0);
        EXPECT_LT(fresnelDielectric(1e-3, 1.0, n), 1.0);
    }
    // cos beyond [0, 1] is clamped.
    EXPECT_EQ(fresnelDielectric(-0.5, 1.0, 1.5), fresnelDielectric(0.0, 1.0, 1.5));
    EXPECT_EQ(fresnelDielectric(1.5, 1.0, 1.5), fresnelDielectric(1.0, 1.0, 1.5));
}

TEST(Shading, FresnelLeavesOnlySPolarisedLightAtBrewstersAngle) {
    // At tan(theta) = n2 / n1 the p reflection vanishes and r_s = (n1^2 - n2^2) / (n1^2 + n2^2).
    for (const auto& [n1, n2] : {std::pair{1.0, 1.5}, std::pair{1.5, 1.0}, std::pair{1.33, 2.42}}) {
        const double cosB = n1 / std::hypot(n1, n2), rs = (n1 * n1 - n2 * n2) / (n1 * n1 + n2 * n2);
        EXPECT_NEAR(fresnelDielectric(cosB, n1, n2), 0.5 * rs * rs, 1e-14) << n1 << " -> " << n2;
    }
}

TEST(Shading, FresnelIsTheSameBothWaysThroughAnInterface) {
    // Reciprocity: the light refracted from n1 at theta into n2 at theta' reflects as much as the
    // light going back from n2 at theta' into n1.
    const double n1 = 1.0, n2 = 1.5;
    for (int i = 0; i <= 20; ++i) {
        const double cosI = i / 20.0, sinT = n1 / n2 * std::sqrt(1.0 - cosI * cosI);
        const double cosT = std::sqrt(1.0 - sinT * sinT);
        EXPECT_NEAR(fresnelDielectric(cosI, n1, n2), fresnelDielectric(cosT, n2, n1), 1e-12) << "cos " << cosI;
    }
    // No interface, no reflection.
    for (double c : {0.1, 0.5, 0.9}) EXPECT_NEAR(fresnelDielectric(c, 1.33, 1.33), 0.0, 1e-15);
}

// pi * integral over [0, 1] of D(sqrt(u)) du: the projected area of the microfacets, which a
// microfacet distribution D(n.h) makes 1 (2 pi integral of D(mu) mu dmu, u = mu^2).
template <class Distribution>
double projectedArea(Distribution d) {
    const int steps = 200000;  // Simpson; fine enough for the sharpest lobe below (width ~ 1e-4 in u)
    double sum = d(0.0) + d(1.0);
    for (int i = 1; i < steps; ++i) sum += (i % 2 ? 4.0 : 2.0) * d(std::sqrt(double(i) / steps));
    return kPi * sum / (3.0 * steps);
}

TEST(Shading, GgxAndSchlicksDistributionAreNormalised) {
    for (double alpha : {0.01, 0.05, 0.2, 0.5, 1.0}) {
        EXPECT_NEAR(projectedArea([alpha](double nh) { return ggx(nh, alpha); }), 1.0, 1e-6) << "alpha " << alpha;
        // At the peak D = 1 / (pi alpha^2).
        EXPECT_NEAR(ggx(1.0, alpha) * kPi * alpha * alpha, 1.0, 1e-12);
    }
    for (double r : {1e-4, 0.01, 0.1, 0.5, 1.0})
        EXPECT_NEAR(projectedArea([r](double t) { return schlickZ(t, r); }), 1.0, 1e-6) << "r " << r;
    for (double t : {0.0, 0.3, 1.0}) EXPECT_NEAR(schlickZ(t, 1.0), 1.0 / kPi, 1e-15);  // r = 1: uniform
}

TEST(Shading, SmithMaskingIsOneFacingTheNormalAndZeroAtTheHorizon) {
    for (double alpha : {1e-3, 0.1, 0.5, 1.0}) {
        EXPECT_DOUBLE_EQ(smithG1(1.0, alpha), 1.0);
        EXPECT_EQ(smithG1(0.0, alpha), 0.0);
        EXPECT_LT(smithG1(0.2, alpha), smithG1(0.4, alpha));
    }
    EXPECT_DOUBLE_EQ(smithG1(0.3, 0.0), 1.0);  // a mirror masks nothing
}

TEST(Shading, CookTorranceAtNormalIncidenceIsTheFresnelPeak) {
    // n = v = l: h = n, D = 1 / (pi alpha^2), G = 1, so F0 / (4 pi alpha^2).
    const glm::dvec3 n = glm::normalize(glm::dvec3(0.2, -0.4, 0.9));
    for (const auto& [n1, n2] : {std::pair{1.0, 1.5}, std::pair{1.33, 1.0}})
        for (double alpha : {0.01, 0.1, 0.5}) {
            const double r0 = (n1 - n2) / (n1 + n2);
            // n.h rounds to within an ulp of 1, and the peak's denominator alpha^2 is 1/alpha^2
            // times as sensitive to it.
            EXPECT_NEAR(cookTorrance(n, n, n, alpha, n1, n2) / (r0 * r0 / (4.0 * kPi * alpha * alpha)), 1.0, 1e-10);
        }
    // Roughness below 1e-3 is 1e-3 (a finite peak).
    EXPECT_EQ(cookTorrance(n, n, n, 1e-5, 1.0, 1.5), cookTorrance(n, n, n, 1e-3, 1.0, 1.5));
    // Nothing below the horizon, on either side.
    const glm::dvec3 up = around(n, 0.7, 0.3), down = around(n, -0.2, 1.0);
    EXPECT_EQ(cookTorrance(n, up, down, 0.3, 1.0, 1.5), 0.0);
    EXPECT_EQ(cookTorrance(n, down, up, 0.3, 1.0, 1.5), 0.0);
}

TEST(Shading, ReceiverWithSchlickParameterOneIsLambertian) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 200; ++i) {
        const glm::dvec3 n = around(glm::dvec3(0, 0, 1), 2.0 * u(rng) - 1.0, 2.0 * kPi * u(rng));
        const glm::dvec3 v = around(n, std::max(1e-4, u(rng)), 2.0 * kPi * u(rng));
        const glm::dvec3 l = around(n, std::max(1e-4, u(rng)), 2.0 * kPi * u(rng));
        const glm::dvec3 albedo(u(rng), u(rng), u(rng));
        const glm::dvec3 f = receiverBrdfCos(albedo, 1.0, n, v, l), want = albedo / kPi * glm::dot(n, l);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(f[c], want[c], 1e-15 * (1.0 + want[c])) << "sample " << i;
    }
    const glm::dvec3 n(0, 0, 1), up = glm::normalize(glm::dvec3(0.3, 0, 1)), down(0.6, 0, -0.8);
    EXPECT_EQ(receiverBrdfCos(glm::dvec3(1), 1.0, n, up, down), glm::dvec3(0.0));
    EXPECT_EQ(receiverBrdfCos(glm::dvec3(1), 0.2, n, down, up), glm::dvec3(0.0));
}

TEST(Shading, BrdfsAreReciprocal) {
    // f(v, l) = f(l, v): the functions return f times n.l.
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const glm::dvec3 n = glm::normalize(glm::dvec3(0.1, 0.3, 1.0));
    for (int i = 0; i < 100; ++i) {
        const glm::dvec3 v = around(n, 0.05 + 0.95 * u(rng), 2.0 * kPi * u(rng));
        const glm::dvec3 l = around(n, 0.05 + 0.95 * u(rng), 2.0 * kPi * u(rng));
        const double nl = glm::dot(n, l), nv = glm::dot(n, v), s = u(rng), alpha = 0.05 + u(rng);
        const double a = receiverBrdfCos(glm::dvec3(0.7), s, n, v, l).g / nl;
        const double b = receiverBrdfCos(glm::dvec3(0.7), s, n, l, v).g / nv;
        EXPECT_NEAR(a, b, 1e-12 * std::max(1.0, a)) << "sample " << i;
        const double c = cookTorrance(n, v, l, alpha, 1.0, 1.5) / nl, d = cookTorrance(n, l, v, alpha, 1.0, 1.5) / nv;
        EXPECT_NEAR(c, d, 1e-12 * std::max(1.0, c)) << "sample " << i;
    }
}

// ---------------------------------------------------------------------------------------------
// The shaders' forms against the C++ ones

// One sample of shading_probe.comp's input (5 vec4) and the outputs it writes (2 vec4).
constexpr int kProbeInputs = 20, kProbeOutputs = 8;
using ProbeInput = std::array<float, kProbeInputs>;
using ProbeOutput = std::array<double, kProbeOutputs>;
const char* const kOutputNames[kProbeOutputs] = {"fresnelDielectric", "cookTorrance",       "ggx",
                                                 "schlickZ",          "receiverBrdfCos.r", "receiverBrdfCos.g",
                                                 "receiverBrdfCos.b", "smithG1"};
// The inputs that are components of a unit vector or a cosine (errors relative to 1), not scales.
constexpr bool kUnitScale[kProbeInputs] = {true, true, true, true, true, true, true, false, true, true,
                                           true, false, false, false, false, false, false, true, false, false};

// What the probe computes, in double precision from the same (float) inputs.
ProbeOutput evaluateOnCpu(const std::array<double, kProbeInputs>& x) {
    const glm::dvec3 n(x[0], x[1], x[2]), v(x[4], x[5], x[6]), l(x[8], x[9], x[10]), albedo(x[12], x[13], x[14]);
    const double cosI = x[3], etaI = x[7], etaT = x[11], s = x[15], alpha = x[16], t = x[17], r = x[18];
    const glm::dvec3 brdf = receiverBrdfCos(albedo, s, n, v, l);
    return {fresnelDielectric(cosI, etaI, etaT), cookTorrance(n, v, l, alpha, etaI, etaT), ggx(t, alpha), schlickZ(t, r),
            brdf.r, brdf.g, brdf.b, smithG1(t, alpha)};
}

std::array<double, kProbeInputs> widen(const ProbeInput& in) {
    std::array<double, kProbeInputs> x;
    for (int j = 0; j < kProbeInputs; ++j) x[j] = in[j];
    return x;
}

// Many inputs, deterministic: index pairs both ways (total internal reflection where n1 > n2),
// incidence uniform, grazing, near and at the critical angle and out of [0, 1]; view and light
// directions over the hemisphere, grazing, below the horizon, and near the mirror direction
// (the highlight's peak); roughness and Schlick parameters from mirror-like to diffuse.
std::vector<ProbeInput> probeInputs(int count) {
    std::mt19937 rng(20240611);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    auto pick = [&](std::initializer_list<double> values) { return values.begin()[rng() % values.size()]; };
    const double pairs[][2] = {{1.0, 1.33}, {1.33, 1.0}, {1.0, 1.5},  {1.5, 1.0}, {1.33, 1.5},
                               {1.5, 1.33}, {1.0, 2.42}, {2.42, 1.0}, {1.0, 1.0}};
    // A cosine: uniform, grazing (down to 1e-7), near 1, or below the horizon.
    auto cosine = [&](bool below) {
        switch (rng() % 5) {
        case 0: return std::pow(10.0, -7.0 * u(rng));
        case 1: return 1.0 - std::pow(10.0, -7.0 * u(rng));
        case 2: return below ? -u(rng) : u(rng);
        default: return u(rng);
        }
    };
    std::vector<ProbeInput> inputs;
    for (int i = 0; i < count; ++i) {
        const auto& eta = pairs[i % std::size(pairs)];
        double cosI = 0.0;
        if (eta[0] > eta[1] && i % 3 == 0) {  // around the critical angle, down to 1e-8 relative
            const double cosC = std::sqrt(1.0 - (eta[1] / eta[0]) * (eta[1] / eta[0]));
            cosI = rng() % 8 == 0 ? cosC : cosC * (1.0 + (rng() % 2 ? 1 : -1) * std::pow(10.0, -1.0 - 7.0 * u(rng)));
        } else {
            cosI = rng() % 10 == 0 ? pick({0.0, 1.0, -0.25, 1.25}) : cosine(false);
        }
        const glm::dvec3 n = around(glm::dvec3(0, 0, 1), 2.0 * u(rng) - 1.0, 2.0 * kPi * u(rng));
        const glm::dvec3 v = around(n, cosine(true), 2.0 * kPi * u(rng));
        glm::dvec3 l;
        if (rng() % 3 == 0) {  // near the mirror direction: n.h close to 1
            const glm::dvec3 mirror = glm::reflect(-v, n);
            l = around(mirror, std::cos(pick({0.0, 1e-4, 1e-3, 1e-2, 0.1})), 2.0 * kPi * u(rng));
        } else {
            l = around(n, cosine(true), 2.0 * kPi * u(rng));
        }
        const double s = rng() % 2 ? pick({0.0, 1e-3, 0.01, 0.1, 0.5, 0.9, 1.0}) : u(rng);
        const double alpha = rng() % 2 ? pick({1e-3, 0.01, 0.03, 0.1, 0.3, 1.0}) : 1e-3 + u(rng);
        const double t = rng() % 4 == 0 ? pick({0.0, 1.0}) : rng() % 2 ? 1.0 - std::pow(10.0, -7.0 * u(rng)) : u(rng);
        const double r = rng() % 2 ? pick({1e-3, 0.01, 0.1, 0.5, 1.0}) : 1e-3 + u(rng);
        ProbeInput in{};
        const double values[kProbeInputs] = {n.x, n.y, n.z, cosI,   v.x,    v.y,    v.z, eta[0], l.x, l.y,
                                             l.z, eta[1], u(rng), u(rng), u(rng), s,   alpha,  t,   r,   0.0};
        for (int j = 0; j < kProbeInputs; ++j) in[j] = float(values[j]);
        inputs.push_back(in);
    }
    return inputs;
}

// How far the shaders' float result may lie from the double one at the same inputs. Every float
// operation rounds: add and multiply to 1/2 ulp, division, sqrt and normalize (inversesqrt) to
// at most a few ulp, as Vulkan allows. To first order the result then moves as the double form
// does when its inputs move by a few ulp, which is measured here: the largest change of the
// double form over the inputs moved by kInputUlps ulp (of 1 for unit vectors and cosines, of
// themselves for the rest), each alone both ways and all together in random directions, taken
// twice. That covers the ill-conditioned places: the critical angle (1 - sin^2 cancels, and the
// float and double forms may fall on either side of total internal reflection) and the horizon
// (n.l or n.v changes sign). Two more terms: kResultUlps ulp of the result for the roundings of
// the longest chain (cookTorrance, about 40 operations of at most 2.5 ulp each), and at the
// highlight's peak, where n.h is stationary in the directions (moving them does not show it)
// but its float value still rounds by an ulp of 1 while the lobe is as sharp as 1/alpha^2,
// twice the distribution's relative change when n.h moves by kInputUlps ulp.
constexpr double kUlp = 1.0 / (1 << 24);
constexpr double kInputUlps = 16.0, kResultUlps = 128.0;

ProbeOutput tolerance(const ProbeInput& in, const ProbeOutput& cpu, std::mt19937& rng) {
    const auto x = widen(in);
    auto moved = [&](int j, double sign) {
        return sign * kInputUlps * kUlp * (kUnitScale[j] ? std::max(1.0, std::abs(x[j])) : std::abs(x[j]));
    };
    ProbeOutput spread{};
    auto widenBy = [&](const std::array<double, kProbeInputs>& y) {
        const ProbeOutput f = evaluateOnCpu(y);
        for (int k = 0; k < kProbeOutputs; ++k) spread[k] = std::max(spread[k], std::abs(f[k] - cpu[k]));
    };
    for (int j = 0; j < kProbeInputs; ++j)
        for (double sign : {-1.0, 1.0}) {
            auto y = x;
            y[j] += moved(j, sign);
            widenBy(y);
        }
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int trial = 0; trial < 8; ++trial) {
        auto y = x;
        for (int j = 0; j < kProbeInputs; ++j) y[j] += moved(j, u(rng));
        widenBy(y);
    }
    // The peak: the distributions' relative change when n.h drops by kInputUlps ulp of 1.
    const glm::dvec3 n(x[0], x[1], x[2]), v(x[4], x[5], x[6]), l(x[8], x[9], x[10]);
    const double nh = glm::dot(n, glm::normalize(l + v)), lower = nh - kInputUlps * kUlp;
    auto relativeChange = [](double a, double b) { return a > 0.0 ? std::abs(1.0 - b / a) : 0.0; };
    const double alpha = std::max(x[16], 1e-3), r = std::max(x[15], 1e-3);
    const double peakD = std::isfinite(nh) && nh > 0.0 ? relativeChange(ggx(nh, alpha), ggx(lower, alpha)) : 0.0;
    const double peakZ = std::isfinite(nh) && nh > 0.0 ? relativeChange(schlickZ(nh, r), schlickZ(lower, r)) : 0.0;
    ProbeOutput tol;
    for (int k = 0; k < kProbeOutputs; ++k) {
        const double peak = k == 1 ? peakD : (k >= 4 && k <= 6) ? peakZ : 0.0;
        tol[k] = 2.0 * spread[k] + (kResultUlps * kUlp + 2.0 * peak) * std::abs(cpu[k]);
    }
    return tol;
}

TEST_F(VulkanTest, ShadingModelsOnTheDeviceMatchTheirDoublePrecisionForms) {
    constexpr int kSamples = 8192;
    const std::vector<ProbeInput> inputs = probeInputs(kSamples);

    SweepLayout layout(context());
    vk::PipelineCache cache(context(), layout.pipelineLayout());
    vk::CommandStream stream(context(), "shading probe commands");
    const VkBufferUsageFlags usage =
        VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
    vk::Buffer inBuffer(context(), sizeof(ProbeInput) * kSamples, usage, vk::MemoryUse::DeviceLocal, "shading probe input");
    vk::Buffer outBuffer(context(), 8 * sizeof(float) * kSamples, usage, vk::MemoryUse::DeviceLocal,
                         "shading probe output");
    vk::upload(stream, inBuffer, inputs.data(), inBuffer.size());
    layout.bind(gpu::BINDING_LIGHT_RAYS, inBuffer);
    layout.bind(gpu::BINDING_VIEW_RECORDS, outBuffer);

    vk::Recorder rec(stream.begin());
    rec.bindDescriptorSet(layout.pipelineLayout(), layout.set());
    rec.bindPipeline(cache.get(CAUSTICA_SHADER(shading_probe)));
    rec.dispatchCovering(kSamples, 1, 64, 1);
    stream.submit();
    std::vector<float> gpu(8 * std::size_t(kSamples));
    vk::download(stream, outBuffer, gpu.data(), gpu.size() * sizeof(float));

    std::mt19937 rng(5);
    int failures = 0, totalReflection = 0, nearCritical = 0, grazing = 0, peaks = 0, belowHorizon = 0;
    std::vector<double> relativeTolerances, relativeErrors;
    double worst = 0.0;
    for (int i = 0; i < kSamples; ++i) {
        const ProbeInput& in = inputs[std::size_t(i)];
        const auto x = widen(in);
        const ProbeOutput cpu = evaluateOnCpu(x), tol = tolerance(in, cpu, rng);
        for (int k = 0; k < kProbeOutputs; ++k) {
            const double got = gpu[std::size_t(i) * 8 + std::size_t(k)], error = std::abs(got - cpu[k]);
            const bool ok = error <= tol[k];  // false for NaN and infinity too
            if (!ok && ++failures <= 20)
                ADD_FAILURE() << fmt::format("sample {} {}: device {:.9g}, double {:.9g}, error {:.3g} > tolerance {:.3g}",
                                             i, kOutputNames[k], got, cpu[k], error, tol[k])
                              << fmt::format("\n  inputs {}", fmt::join(in, " "));
            if (cpu[k] != 0.0) {
                relativeTolerances.push_back(tol[k] / std::abs(cpu[k]));
                relativeErrors.push_back(error / std::abs(cpu[k]));
                if (tol[k] > 0.0) worst = std::max(worst, error / tol[k]);
            }
        }
        // What the inputs covered.
        const double cosI = std::clamp(x[3], 0.0, 1.0), ratio = x[7] / x[11];
        const double sinT2 = ratio * ratio * (1.0 - cosI * cosI);
        totalReflection += sinT2 >= 1.0;
        nearCritical += std::abs(1.0 - sinT2) < 1e-4;
        const glm::dvec3 n(x[0], x[1], x[2]), v(x[4], x[5], x[6]), l(x[8], x[9], x[10]);
        const double nv = glm::dot(n, v), nl = glm::dot(n, l);
        grazing += (nv > 0.0 && nv < 1e-3) || (nl > 0.0 && nl < 1e-3) || (x[3] > 0.0 && x[3] < 1e-3);
        belowHorizon += nv <= 0.0 || nl <= 0.0;
        peaks += nv > 0.0 && nl > 0.0 && glm::dot(n, glm::normalize(l + v)) > 1.0 - 1e-6;
    }
    EXPECT_EQ(failures, 0);
    // The inputs reach every case, and the tolerance is tight where the forms are well
    // conditioned (most inputs): the median holds the float forms to 14 bits.
    EXPECT_GT(totalReflection, kSamples / 20);
    EXPECT_GT(nearCritical, kSamples / 50);
    EXPECT_GT(grazing, kSamples / 10);
    EXPECT_GT(belowHorizon, kSamples / 10);
    EXPECT_GT(peaks, kSamples / 50);
    std::sort(relativeTolerances.begin(), relativeTolerances.end());
    const double median = relativeTolerances[relativeTolerances.size() / 2];
    std::sort(relativeErrors.begin(), relativeErrors.end());
    const double medianError = relativeErrors[relativeErrors.size() / 2];
    EXPECT_LT(median, 1.0 / (1 << 14));
    std::printf("[shading] %d samples x %d functions on the device: total internal reflection %d, near the critical "
                "angle %d, grazing %d, below the horizon %d, highlight peaks %d; median relative error %.2g, "
                "median relative tolerance %.2g, worst error / tolerance %.2g\n",
                kSamples, kProbeOutputs, totalReflection, nearCritical, grazing, belowHorizon, peaks, medianError, median,
                worst);
}

}  // namespace
}  // namespace caustica
