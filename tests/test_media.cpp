// Participating media (docs/method.md, "Participating media (eq. 3-4)"): Henyey-Greenstein's
// phase function and its sampling (caustica_shading.h in double precision), the sweep's single
// scattering, extinction and emission of homogeneous slabs against their closed forms, the
// reference against the sweep on a small smoke slab, and the scene language's keys and errors
// (the specialization: test_specialization.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <glm/glm.hpp>

#include <caustica/dsl/format.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/features.hpp>
#include <caustica/pack.hpp>
#include <caustica/reference.hpp>
#include <caustica/renderer.hpp>
#include <caustica_shading.h>

#include "render_test.hpp"
#include "sweep_test.hpp"

using namespace caustica;
using shading::henyeyGreenstein;
using shading::henyeyGreensteinSample;
using shading::henyeyGreensteinSampleCos;
using shading::mediumPathIntegral;

namespace {

constexpr double kPi = 3.14159265358979323846;

// The integral over the sphere of f(cos theta), 2 pi times the integral over cos theta in
// [-1, 1], by Simpson's rule on n intervals (fine enough for the peak of g = +-0.99, 0.01 wide).
template <class F>
double sphere(F f, int n = 2000000) {
    const double h = 2.0 / n;
    double sum = f(-1.0) + f(1.0);
    for (int i = 1; i < n; ++i) sum += f(-1.0 + i * h) * (i % 2 ? 4.0 : 2.0);
    return 2.0 * kPi * sum * h / 3.0;
}

class PhaseG : public ::testing::TestWithParam<double> {};

std::string gName(const ::testing::TestParamInfo<double>& info) {
    std::string s = fmt::format("G{}", info.param);
    for (char& c : s)
        if (c == '-') c = 'm';
        else if (c == '.') c = 'p';
    return s;
}

}  // namespace

// Henyey-Greenstein's phase function integrates to 1 over the sphere and has mean cosine g.
TEST_P(PhaseG, IsNormalisedWithMeanCosineG) {
    const double g = GetParam();
    EXPECT_NEAR(sphere([g](double c) { return henyeyGreenstein(c, g); }), 1.0, 1e-6);
    EXPECT_NEAR(sphere([g](double c) { return c * henyeyGreenstein(c, g); }), g, 1e-6);
}

// Its sampling routine's cosines fall into 40 bins of cos theta as the phase function's integral
// over each bin says (its distribution in closed form, checked against the integral; within 4
// standard deviations of the count), their mean is g, and the
// directions it builds are unit vectors at that cosine to the direction of travel.
TEST_P(PhaseG, SamplingMatchesTheDistribution) {
    const double g = GetParam();
    constexpr int kBins = 40, kSamples = 400000;
    std::vector<int> counts(kBins, 0);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    double mean = 0.0;
    for (int i = 0; i < kSamples; ++i) {
        const double c = henyeyGreensteinSampleCos(g, uniform(rng));
        ASSERT_GE(c, -1.0);
        ASSERT_LE(c, 1.0);
        mean += c;
        counts[std::min(kBins - 1, int((c + 1.0) / 2.0 * kBins))]++;
    }
    EXPECT_NEAR(mean / kSamples, g, 4.0 / std::sqrt(double(kSamples)));
    // The phase function's distribution of cos theta, its integral over [-1, x] in closed form:
    // (1 - g^2) / (2 g) (1 / sqrt(1 + g^2 - 2 g x) - 1 / (1 + g)); (1 + x) / 2 for g = 0.
    const auto cdf = [g](double x) {
        if (g == 0.0) return 0.5 * (1.0 + x);
        return (1.0 - g * g) / (2.0 * g) * (1.0 / std::sqrt(1.0 + g * g - 2.0 * g * x) - 1.0 / (1.0 + g));
    };
    EXPECT_NEAR(cdf(1.0), 1.0, 1e-12);
    EXPECT_NEAR(sphere([g](double c) { return c <= 0.25 ? henyeyGreenstein(c, g) : 0.0; }, 200000), cdf(0.25), 1e-4);
    for (int b = 0; b < kBins; ++b) {
        const double lo = -1.0 + 2.0 * b / kBins, hi = lo + 2.0 / kBins;
        const double p = cdf(hi) - cdf(lo);  // the probability of the bin
        const double expected = p * kSamples, sigma = std::sqrt(std::max(expected * (1.0 - p), 1.0));
        EXPECT_NEAR(counts[b], expected, 4.0 * sigma + 1.0) << "bin " << b << " [" << lo << ", " << hi << ")";
    }
    const glm::dvec3 w = glm::normalize(glm::dvec3(0.3, -0.8, 0.5));
    for (int i = 0; i < 1000; ++i) {
        const double u1 = uniform(rng), u2 = uniform(rng);
        const glm::dvec3 s = henyeyGreensteinSample(w, g, u1, u2);
        EXPECT_NEAR(glm::length(s), 1.0, 1e-9);
        EXPECT_NEAR(glm::dot(s, w), henyeyGreensteinSampleCos(g, u1), 1e-9);
    }
}

INSTANTIATE_TEST_SUITE_P(Media, PhaseG, ::testing::Values(-0.99, -0.5, 0.0, 0.3, 0.8, 0.99), gName);

// The transmittance integrated over a path: the closed form and its small-tau branch agree with
// the integral.
TEST(Media, PathIntegralMatchesTheIntegral) {
    for (double sigma : {0.0, 1e-6, 0.5, 3.0, 40.0})
        for (double len : {0.01, 0.3, 2.0}) {
            double sum = 0.0;
            const int n = 20000;
            for (int i = 0; i < n; ++i) sum += std::exp(-sigma * (i + 0.5) * len / n) * len / n;
            EXPECT_NEAR(mediumPathIntegral(sigma, len), sum, 1e-6 * sum) << sigma << " " << len;
        }
}

// ---------------------------------------------------------------------------------------------
// The scene language.

namespace {
using Lines = std::vector<std::string>;
Lines diagnostics(const std::string& text) {
    Lines out;
    for (auto& d : parseSceneText(text, "t.scene").diagnostics) out.push_back(d.str());
    return out;
}
std::string withMaterial(const std::string& material) {
    return "light { direction 0 -1 -1 irradiance 1 1 1 }\n" + material +
           "\nobject o { material m  sphere { center 0 0 0 radius 1 } }\n";
}
}  // namespace

TEST(MediaScene, KeysGiveTheMedium) {
    LoadResult r = parseSceneText(withMaterial("material m { ior 1.33  absorption 0.2 0.2 0.2  scattering 3 2 1  phase 0.7 }"), "t.scene");
    ASSERT_TRUE(r.ok());
    const Material& milk = r.scene->materials[0];
    EXPECT_TRUE(milk.transparent);
    EXPECT_EQ(milk.ior, 1.33);
    EXPECT_EQ(milk.scattering, glm::dvec3(3, 2, 1));
    EXPECT_EQ(milk.phase, 0.7);
    // Without an ior a medium is transparent with index 1.
    r = parseSceneText(withMaterial("material m { scattering 0.8 0.8 0.8  phase -0.3 }"), "t.scene");
    ASSERT_TRUE(r.ok());
    EXPECT_TRUE(r.scene->materials[0].transparent);
    EXPECT_EQ(r.scene->materials[0].ior, 1.0);
    EXPECT_EQ(r.scene->materials[0].phase, -0.3);
    EXPECT_TRUE(deriveFeatures(*r.scene).hasScattering);
    EXPECT_FALSE(deriveFeatures(*r.scene).hasEmission);
    r = parseSceneText(withMaterial("material m { emission 0.4 0.1 0 }"), "t.scene");
    ASSERT_TRUE(r.ok());
    EXPECT_TRUE(r.scene->materials[0].transparent);
    EXPECT_EQ(r.scene->materials[0].emission, glm::dvec3(0.4, 0.1, 0.0));
    EXPECT_TRUE(deriveFeatures(*r.scene).hasEmission);
    EXPECT_FALSE(deriveFeatures(*r.scene).hasScattering);
}

TEST(MediaScene, BadValuesAreLocated) {
    EXPECT_EQ(diagnostics(withMaterial("material m { scattering 1 -2 0 }")),
              Lines{"t.scene:2:27: error: 'scattering' must not be negative, got -2"});
    EXPECT_EQ(diagnostics(withMaterial("material m { ior 1.3  emission -0.1 0 0 }")),
              Lines{"t.scene:2:32: error: 'emission' must not be negative, got -0.1"});
    EXPECT_EQ(diagnostics(withMaterial("material m { scattering 1 1 1  phase 1 }")),
              Lines{"t.scene:2:38: error: 'phase' must be in (-1, 1), got 1"});
    EXPECT_EQ(diagnostics(withMaterial("material m { ior 1.5  phase -1.5 }")),
              Lines{"t.scene:2:29: error: 'phase' must be in (-1, 1), got -1.5"});
    // A receiver has no medium.
    EXPECT_EQ(diagnostics(withMaterial("material m { albedo 0.5 0.5 0.5  scattering 1 1 1 }")),
              Lines{"t.scene:2:34: error: parameter 'scattering' is not used by an opaque receiver (one with "
                    "'albedo', 'schlick' or 'coat' and no 'ior'): a medium is transparent"});
    EXPECT_EQ(diagnostics(withMaterial("material m { schlick 0.5  emission 1 1 1 }")),
              Lines{"t.scene:2:27: error: parameter 'emission' is not used by an opaque receiver (one with "
                    "'albedo', 'schlick' or 'coat' and no 'ior'): a medium is transparent"});
    EXPECT_EQ(diagnostics(withMaterial("material m { phase 0.5 }")),
              Lines{"t.scene:2:14: error: parameter 'phase' is not used by an opaque receiver (one with "
                    "'albedo', 'schlick' or 'coat' and no 'ior'): a medium is transparent"});
    EXPECT_EQ(diagnostics(withMaterial("material m { scattering 1 1 1  albedo 0.5 0.5 0.5 }")),
              Lines{"t.scene:2:14: error: parameter 'scattering' is not used by an opaque receiver (one with "
                    "'albedo', 'schlick' or 'coat' and no 'ior'): a medium is transparent"});
}

TEST(MediaScene, FormatKeepsTheKeys) {
    const std::string text = withMaterial("material m { phase 0.25  emission 0.5 0 0.1  scattering 1 2 3  absorption 0.1 0.1 0.1 }");
    const std::string formatted = formatSceneText(text, "t.scene");
    for (const char* key : {"scattering 1 2 3", "phase 0.25", "emission 0.5 0 0.1", "absorption 0.1 0.1 0.1"})
        EXPECT_NE(formatted.find(key), std::string::npos) << key << " in\n" << formatted;
    const LoadResult a = parseSceneText(text, "t.scene"), b = parseSceneText(formatted, "f.scene");
    ASSERT_TRUE(a.ok() && b.ok()) << formatted;
    EXPECT_EQ(a.scene->materials[0].scattering, b.scene->materials[0].scattering);
    EXPECT_EQ(a.scene->materials[0].phase, b.scene->materials[0].phase);
    EXPECT_EQ(a.scene->materials[0].emission, b.scene->materials[0].emission);
    EXPECT_EQ(formatSceneText(formatted, "f.scene"), formatted);
}

// A model built in code is checked as the file is: a medium on an opaque receiver, a phase outside
// (-1, 1) or a negative scattering is refused before anything is packed.
TEST(MediaScene, ModelsBuiltInCodeAreChecked) {
    const LoadResult r = parseSceneText(withMaterial("material m { scattering 1 1 1 }"), "t.scene");
    ASSERT_TRUE(r.ok());
    EXPECT_NO_THROW(checkSceneModel(*r.scene));
    Scene s = *r.scene;
    s.materials[0].phase = 1.0;
    EXPECT_THROW(checkSceneModel(s), std::invalid_argument);
    s = *r.scene;
    s.materials[0].scattering = glm::dvec3(1.0, -1.0, 0.0);
    EXPECT_THROW(checkSceneModel(s), std::invalid_argument);
    s = *r.scene;
    s.materials[0].transparent = false;  // an opaque receiver with a medium
    EXPECT_THROW(checkSceneModel(s), std::invalid_argument);
    // Packed, the medium reaches the GPU material.
    const PackedScene packed = packScene(*r.scene);
    EXPECT_EQ(packed.materials[0].scattering, glm::vec3(1.0f));
    EXPECT_EQ(packed.materials[0].ior, 1.0f);
}

// ---------------------------------------------------------------------------------------------
// The sweep against closed forms. The camera looks straight down (fov 10: the centre pixel's ray
// is vertical within 0.2 degrees) at a horizontal slab between heights 0.5 - d and 0.5, with
// nothing behind it (a black environment, no floor) unless a case adds one.

namespace {

class MediaRender : public test::RenderTest {
protected:
    ImageRGBA render(const std::string& text) {
        RenderResult r = renderer().render(parseScene(text, "media.scene"));
        EXPECT_EQ(r.viewRecordsDropped, 0u);
        for (float v : r.image.pixels) EXPECT_TRUE(std::isfinite(v)) << "non-finite pixel";
        return r.image;
    }
};

std::string slabScene(const std::string& material, double thickness, double lightDeg, int slices,
                      const std::string& extra = "") {
    const double a = glm::radians(lightDeg);
    return fmt::format(R"(
render {{ width 32 height 32 slices {} }}
camera {{ eye 0 3 0.001  target 0 0 0  up 0 0 -1  fov 10 }}
light {{ direction {} {} 0  irradiance 2 2 2 }}
bounds {{ min -0.8 -0.05 -0.8  max 0.8 0.8 0.8 }}
material slab {{ {} }}
object slab {{ material slab  intersect {{ plane {{ point 0 0.5 0  normal 0 1 0 }}  plane {{ point 0 {} 0  normal 0 -1 0 }} }} }}
{})",
                       slices, std::sin(a), -std::cos(a), material, 0.5 - thickness, extra);
}

// The closed form above for pixel (x, y) of a slab scene, the light's irradiance 2.
double slabSingleScattering(const Scene& scene, int x, int y, double lightDeg, double d, double sa, double ss, double g) {
    const double a = glm::radians(lightDeg), cosT = std::cos(a);
    const glm::dvec3 l(std::sin(a), -cosT, 0.0), v = -test::pixelRay(scene, x, y).dir;
    const double cosA = v.y, k = 1.0 / cosT + 1.0 / cosA, st = sa + ss;
    return ss * henyeyGreenstein(glm::dot(l, v), g) * 2.0 * (1.0 - std::exp(-st * d * k)) / (st * k * cosA);
}

struct SingleCase {
    const char* name;
    double g, lightDeg, thickness;
    glm::dvec3 absorption, scattering;
    int slices;
};

class SingleScattering : public MediaRender, public ::testing::WithParamInterface<SingleCase> {};

}  // namespace

// Single scattering of a directional light E at angle theta from the vertical in the slab, seen
// from above along v (at alpha from the vertical, towards the eye): at depth h below the top the
// light has come h / cos(theta) through the medium and goes h / cos(alpha) on to the eye, so
// L = sigma_s p(l . v) E (1 - e^{-sigma_t d k}) / (sigma_t k cos(alpha)) with
// k = 1 / cos(theta) + 1 / cos(alpha), per channel and pixel; the sweep within 2 % over the image
// (the bounds' edge, where the light enters through the side, left out).
TEST_P(SingleScattering, SlabMatchesTheClosedForm) {
    const SingleCase& c = GetParam();
    const std::string material =
        fmt::format("absorption {} {} {}  scattering {} {} {}  phase {}", c.absorption.x, c.absorption.y, c.absorption.z,
                    c.scattering.x, c.scattering.y, c.scattering.z, c.g);
    const Scene scene = parseScene(slabScene(material, c.thickness, c.lightDeg, c.slices), "slab.scene");
    const ImageRGBA img = render(slabScene(material, c.thickness, c.lightDeg, c.slices));
    double worst = 0.0;
    std::string where;
    for (int y = 2; y < img.height - 2; ++y)
        for (int x = 2; x < img.width - 2; ++x)
            for (int ch = 0; ch < 3; ++ch) {
                const double want = slabSingleScattering(scene, x, y, c.lightDeg, c.thickness, c.absorption[ch],
                                                         c.scattering[ch], c.g);
                const double e = std::abs(img.at(x, y)[ch] / want - 1.0);
                if (e > worst) {
                    worst = e;
                    where = fmt::format("channel {} at {},{}: {} where the closed form is {}", ch, x, y, img.at(x, y)[ch], want);
                }
            }
    std::printf("[media] %s: largest relative error %.4f (%s)\n", c.name, worst, where.c_str());
    EXPECT_LE(worst, 0.02) << c.name << ", " << where;
}

INSTANTIATE_TEST_SUITE_P(
    Media, SingleScattering,
    ::testing::Values(SingleCase{"Smoke", 0.3, 30.0, 0.3, {0, 0, 0}, {0.5, 1.0, 2.0}, 32},
                      SingleCase{"BackScatteringAbsorbing", -0.6, 20.0, 0.2, {0.4, 0.2, 0.0}, {1.5, 3.0, 0.6}, 48},
                      SingleCase{"IsotropicThick", 0.0, 45.0, 0.4, {0, 0, 0}, {4.0, 2.0, 1.0}, 64}),
    [](const ::testing::TestParamInfo<SingleCase>& info) { return std::string(info.param.name); });

namespace {

// A box of medium off to the side, out of the camera's view, lit at 45 degrees: the light to the
// floor below the camera passes 0.3 through its height, 0.3 sqrt 2 of path.
std::string shadowScene(const std::string& material) {
    return fmt::format(R"(
render {{ width 32 height 32 slices 32 }}
camera {{ eye 0 3 0.001  target 0 0 0  up 0 0 -1  fov 10 }}
light {{ direction -1 -1 0  irradiance 2 2 2 }}
bounds {{ min -1.5 -0.05 -1.5  max 1.5 1 1.5 }}
material box {{ {} }}
material white {{ albedo 1 1 1  schlick 1 }}
object box {{ material box  intersect {{ plane {{ point 0 0.7 0  normal 0 1 0 }}  plane {{ point 0 0.4 0  normal 0 -1 0 }}
                                      plane {{ point 1.2 0 0  normal 1 0 0 }}  plane {{ point 0.3 0 0  normal -1 0 0 }} }} }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                       material);
}

struct ShadowCase {
    const char* name;
    const char* material;
    glm::dvec3 extinction;
};

class MediumShadow : public MediaRender, public ::testing::WithParamInterface<ShadowCase> {};

}  // namespace

// The floor in the medium's shadow gets E cos 45 / pi exp(-sigma_t L): Beer-Lambert through an
// absorber still holds, and a medium that only scatters takes exp(-sigma_s L) out of the light.
TEST_P(MediumShadow, FloorBehindTheMediumFollowsBeerLambert) {
    const ShadowCase& c = GetParam();
    const ImageRGBA img = render(shadowScene(c.material));
    const double path = 0.3 * std::sqrt(2.0);
    for (int ch = 0; ch < 3; ++ch) {
        const double want = 2.0 * std::cos(glm::radians(45.0)) / kPi * std::exp(-c.extinction[ch] * path);
        EXPECT_NEAR(img.at(16, 16)[ch], want, 0.02 * want) << c.name << " channel " << ch;
    }
}

INSTANTIATE_TEST_SUITE_P(
    Media, MediumShadow,
    ::testing::Values(ShadowCase{"Absorber", "ior 1  absorption 0.5 1.5 3", {0.5, 1.5, 3.0}},
                      ShadowCase{"ScatteringOnly", "scattering 0.5 1.5 3  phase 0.4", {0.5, 1.5, 3.0}},
                      ShadowCase{"Both", "absorption 1 0 0.5  scattering 0.5 1.5 1  phase -0.2", {1.5, 1.5, 1.5}}),
    [](const ::testing::TestParamInfo<ShadowCase>& info) { return std::string(info.param.name); });

// A slab that emits E per metre and absorbs sigma_a gives E (1 - e^{-sigma_a d}) / sigma_a (E d
// where it absorbs nothing); seen through an interface of index n, that radiance times the
// transmission 1 - R and 1 / n^2 (the light is off: only the emission shows).
TEST_F(MediaRender, EmissionOfASlabMatchesTheClosedForm) {
    const glm::dvec3 emission(0.4, 1.0, 2.0), absorption(2.0, 0.5, 0.0);
    const double d = 0.3;
    for (double n : {1.0, 1.33}) {
        std::string text = slabScene(fmt::format("ior {}  absorption {} {} {}  emission {} {} {}", n, absorption.x, absorption.y,
                                                 absorption.z, emission.x, emission.y, emission.z),
                                     d, 0.0, 32);
        text.replace(text.find("irradiance 2 2 2"), 16, "irradiance 0 0 0");
        const ImageRGBA img = render(text);
        const double r = ((n - 1.0) / (n + 1.0)) * ((n - 1.0) / (n + 1.0));
        for (int ch = 0; ch < 3; ++ch) {
            const double along = absorption[ch] > 0.0 ? (1.0 - std::exp(-absorption[ch] * d)) / absorption[ch] : d;
            const double want = (1.0 - r) / (n * n) * emission[ch] * along;
            EXPECT_NEAR(img.at(16, 16)[ch], want, 0.01 * want) << "ior " << n << " channel " << ch;
        }
    }
}

// The reference gathers a medium's emission too, also where the medium neither absorbs nor
// scatters (its delta tracking has only null collisions there): a glowing slab of index 1 seen
// from above is E d, per channel, within the estimator's noise over the image's middle.
TEST_F(MediaRender, ReferenceGathersEmissionOfANonAbsorbingSlab) {
    const glm::dvec3 emission(0.4, 1.0, 2.0);
    const double d = 0.3;
    std::string text = slabScene(fmt::format("ior 1  emission {} {} {}", emission.x, emission.y, emission.z), d, 0.0, 16);
    text.replace(text.find("irradiance 2 2 2"), 16, "irradiance 0 0 0");
    Scene scene = parseScene(text, "glow.scene");
    scene.render.width = 16;
    scene.render.height = 16;
    ReferenceOptions options;
    options.spp = 64;
    const ImageRGBA img = referenceRenderer().render(scene, options);
    for (int ch = 0; ch < 3; ++ch) {
        double sum = 0.0;
        int n = 0;
        for (int y = 4; y < 12; ++y)
            for (int x = 4; x < 12; ++x, ++n) sum += img.at(x, y)[ch];
        const double want = emission[ch] * d;
        EXPECT_NEAR(sum / n, want, 0.05 * want) << "channel " << ch;
    }
}

// The reference's volumetric path (delta tracking, next-event estimation by the phase function)
// on a thin back-scattering smoke, per channel from nearly pure absorption to no absorption at
// all: its mean over the image within its noise of the single-scattering closed form and of the
// sweep's mean (the multiple scattering it adds, and the sweep leaves out, is about 4 % of the
// image in the channel that absorbs nothing, optical depth 0.24; where light is scattered forward
// first, g > 0, it is much more, docs/method.md).
TEST_F(MediaRender, ReferenceAgreesWithTheSweepOnSmoke) {
    const double g = -0.5, lightDeg = 30.0, d = 0.3;
    const glm::dvec3 sa(3.0, 1.0, 0.0), ss(0.05, 0.2, 0.8);
    Scene scene = parseScene(slabScene(fmt::format("absorption {} {} {}  scattering {} {} {}  phase {}", sa.x, sa.y, sa.z,
                                                   ss.x, ss.y, ss.z, g),
                                       d, lightDeg, 32),
                             "smoke.scene");
    scene.render.width = 24;
    scene.render.height = 24;
    ReferenceOptions options;
    options.spp = 512;
    const ImageRGBA ref = referenceRenderer().render(scene, options);
    const ImageRGBA sweep = renderer().render(scene).image;
    for (int ch = 0; ch < 3; ++ch) {
        double sumRef = 0.0, sumSweep = 0.0, sumSingle = 0.0;
        for (int y = 0; y < ref.height; ++y)
            for (int x = 0; x < ref.width; ++x) {
                sumRef += ref.at(x, y)[ch];
                sumSweep += sweep.at(x, y)[ch];
                sumSingle += slabSingleScattering(scene, x, y, lightDeg, d, sa[ch], ss[ch], g);
            }
        const double pixels = double(ref.width) * ref.height, single = sumSingle / pixels;
        std::printf("[media] channel %d: reference mean %.5f, sweep mean %.5f, single scattering %.5f\n", ch,
                    sumRef / pixels, sumSweep / pixels, single);
        EXPECT_NEAR(sumRef / pixels, single, 0.06 * single) << "channel " << ch;
        EXPECT_NEAR(sumRef, sumSweep, 0.06 * sumSweep) << "channel " << ch;
    }
}
