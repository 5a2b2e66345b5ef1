// The plane sweep on stiff and extreme cases (docs/stability.md): index contrast, total internal
// reflection, grazing light, stiff absorption, thin and sub-texel features, focal points,
// degenerate geometry and the ends of the sweep's settings. Each case must stay finite and
// energy-bounded with the validation layer silent, follow the analytic answer where one exists,
// or be refused by the scene language with a message naming the case. Tiny sizes throughout
// (lavapipe in CI).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>

#include <caustica/dsl/parser.hpp>
#include <caustica/metrics.hpp>
#include <caustica/pack.hpp>
#include <caustica/reference.hpp>
#include <caustica/renderer.hpp>
#include <caustica_shading.h>
#include <caustica_shared.h>

#include "optics_test.hpp"
#include "param_test.hpp"
#include "render_test.hpp"
#include "sweep_test.hpp"

using namespace caustica;
using caustica::test::kPi;
using caustica::test::luminance;
using caustica::test::pixelRay;
using caustica::test::Ray;

namespace {


struct Stats {
    double lo = 1e300, hi = -1e300;
    int nonFinite = 0;
};

Stats stats(const ImageRGBA& img) {
    Stats s;
    for (std::size_t i = 0; i < img.pixels.size(); ++i) {
        if (i % 4 == 3) continue;
        const float v = img.pixels[i];
        if (!std::isfinite(v)) {
            ++s.nonFinite;
            continue;
        }
        s.lo = std::min(s.lo, double(v));
        s.hi = std::max(s.hi, double(v));
    }
    return s;
}


// One renderer and one reference renderer for the suite (test::RenderTest).
class Stability : public test::RenderTest {
protected:
    ImageRGBA render(const std::string& text) { return render(parseScene(text, "stability.scene")); }
    ImageRGBA render(const Scene& scene) {
        RenderResult r = renderer().render(scene);
        const Stats s = stats(r.image);
        EXPECT_EQ(s.nonFinite, 0) << "non-finite values in " << scene.name;
        EXPECT_GE(s.lo, 0.0) << "negative radiance in " << scene.name;
        return r.image;
    }
};


// Floor flux over the region |x|, |z| <= half seen by the pixels: sum of pi L * footprint.
// Also the brightest floor radiance and the smallest pixel footprint there.
struct FloorFlux {
    double flux = 0.0, peak = 0.0, minArea = 1e300;
    int pixels = 0;
};

FloorFlux floorFlux(const Scene& s, const ImageRGBA& img, double half, glm::dvec4 keepOut) {
    FloorFlux out;
    const glm::dvec3 f = glm::normalize(s.camera.target - s.camera.eye);
    const double side = 2.0 * std::tan(glm::radians(s.camera.fov) * 0.5) / s.render.height;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const Ray ray = pixelRay(s, x, y);
            if (ray.dir.y >= 0.0) continue;
            // Pixels that see the lens (inside a sphere around it) are left out of both renders.
            const glm::dvec3 oc = ray.origin - glm::dvec3(keepOut);
            const double bq = glm::dot(oc, ray.dir), cq = glm::dot(oc, oc) - keepOut.w * keepOut.w;
            if (bq * bq - cq >= 0.0) continue;
            const double t = -ray.origin.y / ray.dir.y;
            const glm::dvec3 p = ray.origin + t * ray.dir;
            if (std::abs(p.x) > half || std::abs(p.z) > half) continue;
            const double c = glm::dot(ray.dir, f);
            const double area = side * side * c * c * c * t * t / std::abs(ray.dir.y);
            const double l = luminance(img.at(x, y));
            out.flux += kPi * l * area;
            out.peak = std::max(out.peak, l);
            out.minArea = std::min(out.minArea, area);
            ++out.pixels;
        }
    return out;
}

// A lens above a white floor, lit straight down (irradiance 1), seen from the side so that the
// lens is outside the view and every pixel sees the floor around the focus directly.
std::string lensScene(const std::string& objects, int slices = 40, int w = 64, int h = 48) {
    return fmt::format(R"(
render {{ width {} height {} slices {}  light_scale 0.25 }}
camera {{ eye 1.3 0.9 0.001  target 0 0 0  up 0 1 0  fov 24 }}
light {{ direction 0 -1 0  irradiance 1 1 1 }}
bounds {{ min -0.6 -0.05 -0.6  max 0.6 0.8 0.6 }}
material white {{ albedo 1 1 1  schlick 1 }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
{}
)",
                       w, h, slices, objects);
}

// Runs a lens scene with and without its objects; checks that the floor flux over the focal
// region is not created (<= the flux without the lens plus the light of the lens's shadow that
// the keep-out hides, +1%), is at least the flux without it
// less `maxLoss` times the light the lens intercepts (aperture, irradiance 1), and that no
// floor pixel is brighter than all the light through the aperture landing on one pixel's
// footprint allows. Returns with/without.
// The lens's aperture is its outline (`radius` > 0 for a round one, `side` > 0 for a square one)
// as the light grid samples it: each texel's ray carries the light of its whole texel, so the
// outline grows by half a texel (at light_scale 0.25 a texel is 0.13 here, against a lens 0.4
// wide). The region (|x|, |z| <= 0.45) holds the whole outline and the light it bends.
double checkLens(Renderer& renderer, const std::string& objects, double radius, double side, glm::dvec4 keepOut, double maxLoss,
                 const char* what, double* peakOut = nullptr, int slices = 40) {
    const Scene with = parseScene(lensScene(objects, slices), "lens.scene");
    const Scene without = parseScene(lensScene("", slices), "lens.scene");
    const double texel = makeFrameParams(with).lightTexel.x;
    const double aperture = radius > 0 ? kPi * (radius + 0.5 * texel) * (radius + 0.5 * texel) : (side + texel) * (side + texel);
    const ImageRGBA a = renderer.render(with).image, b = renderer.render(without).image;
    const Stats sa = stats(a);
    EXPECT_EQ(sa.nonFinite, 0) << what;
    EXPECT_GE(sa.lo, 0.0) << what;
    const FloorFlux fa = floorFlux(with, a, 0.45, keepOut), fb = floorFlux(without, b, 0.45, keepOut);
    EXPECT_GT(fb.pixels, 200) << what;
    // The part of the lens's shadow (its outline straight down) that the keep-out sphere hides
    // from the camera: light the lens takes from there may land in view, in the caustic, so the
    // floor in view may gain up to that much (the reference does: 1.025 times the open floor's
    // flux for the ball of index 1.33).
    double hidden = 0.0;
    {
        const int n = 200;
        const double reach = radius > 0 ? radius + 0.5 * texel : 0.5 * (side + texel), cell = 2.0 * reach / n;
        const glm::dvec3 eye = with.camera.eye, centre(keepOut);
        for (int i = 0; i < n; ++i)
            for (int k = 0; k < n; ++k) {
                const glm::dvec3 p(keepOut.x + (i + 0.5) * cell - reach, 0.0, keepOut.z + (k + 0.5) * cell - reach);
                if (radius > 0 && glm::length(glm::dvec2(p.x - keepOut.x, p.z - keepOut.z)) >= reach) continue;
                const glm::dvec3 d = glm::normalize(p - eye), oc = eye - centre;
                const double bq = glm::dot(oc, d), cq = glm::dot(oc, oc) - keepOut.w * keepOut.w;
                if (bq * bq - cq >= 0.0) hidden += cell * cell;  // irradiance 1 on the floor
            }
    }
    EXPECT_LT(fa.flux, (fb.flux + hidden) * 1.01) << what << ": energy created";
    EXPECT_GT(fa.flux, fb.flux - maxLoss * aperture) << what << ": energy lost";
    const double bound = (aperture / fa.minArea + 1.0) / kPi;
    EXPECT_LT(fa.peak, bound) << what << ": brighter than all the entering flux on one pixel";
    if (peakOut) *peakOut = fa.peak;
    std::printf("[stability] %s: region flux %.4f of %.4f (ratio %.4f, lens intercepts %.4f with the texel %.3f; lost %.2f of it), peak %.3f (E/pi = %.3f, bound %.1f)\n",
                what, fa.flux, fb.flux, fa.flux / fb.flux, aperture, texel, (fb.flux - fa.flux) / aperture, fa.peak, 1.0 / kPi, bound);
    return fa.flux / fb.flux;
}

// The reference the sweep is compared with in these tests: 16 passes of 16 light paths per pixel
// (a few seconds at 48 x 36 or 64 x 48); the coverage is reference.lastCoverage() after it.
ImageRGBA referenceImage(ReferenceRenderer& reference, const Scene& scene, std::uint64_t seed = 1) {
    ReferenceOptions options;
    options.spp = 16;
    options.lightPathsPerPixel = 16;
    options.seed = seed;
    return reference.render(scene, options);
}

}  // namespace

// The pixels that see a ball lens (radius 0.2, centre 0.3 above the floor) are left out.
const glm::dvec4 kBallKeepOut(0, 0.3, 0, 0.21);

// --- index contrast ---------------------------------------------------------------------------

// What a ball of index n (radius r) does with a straight-down beam, by exact refraction at both
// faces (deflection 2 (theta_i - theta_t) towards the axis at impact parameter b), integrated
// over the ball's disc: the light reflected at the front face and, of what enters, at the back
// face (the sweep books both as reflected), and the light it transmits against the sweep
// (dot(d, forward) <= 1e-3), weighted by both faces' Fresnel transmittance.
LightLedger exactBallLedger(double n, double r, const glm::dvec3& forward) {
    const int rings = 400, spokes = 360;
    LightLedger exact{};
    for (int i = 0; i < rings; ++i) {
        const double b = (i + 0.5) / rings;
        const double ti = std::asin(b), tt = std::asin(b / n), deflection = 2.0 * (ti - tt);
        const double r1 = test::fresnel(std::cos(ti), 1.0, n), r2 = test::fresnel(std::cos(tt), n, 1.0);
        const double area = 2.0 * kPi * b * r * r / rings;
        exact.reflected += (r1 + (1.0 - r1) * r2) * area;
        for (int k = 0; k < spokes; ++k) {
            const double phi = 2.0 * kPi * (k + 0.5) / spokes;
            const glm::dvec3 d(-std::sin(deflection) * std::cos(phi), -std::cos(deflection), -std::sin(deflection) * std::sin(phi));
            if (glm::dot(d, forward) <= 1e-3) exact.turnedBack += (1.0 - r1) * (1.0 - r2) * area / spokes;
        }
    }
    return exact;
}

// The light the sweep cannot follow is booked, not lost silently: the light a glass ball (radius
// 0.2, light_scale 1) reflects at its faces and the light it sends out against the sweep (the
// camera axis is 55 degrees from the light here, so the rim's refraction turns light back)
// appear in RenderResult::lightLedger, as exact refraction through the ball books them (within
// 10% and 30%: the light grid samples the disc's rim). None without the ball. A higher index
// reflects more.
TEST_F(Stability, LightTheSweepCannotFollowIsBooked) {
    auto scene = [](const std::string& objects) {
        std::string text = lensScene(objects);
        text.replace(text.find("light_scale 0.25"), 16, "light_scale 1");
        return parseScene(text, "lens.scene");
    };
    const RenderResult open = renderer().render(scene(""));
    ASSERT_EQ(open.lightLedger.size(), 1u);
    EXPECT_EQ(open.lightLedger[0].reflected, 0.0);
    EXPECT_EQ(open.lightLedger[0].turnedBack, 0.0);
    LightLedger ledger[2];
    for (int k = 0; k < 2; ++k) {
        const double n = k == 0 ? 1.5 : 4.0;
        const Scene with = scene(
            fmt::format("material glass {{ ior {} }}\nobject ball {{ material glass  sphere {{ center 0 0.3 0  radius 0.2 }} }}\n", n));
        const RenderResult r = renderer().render(with);
        ASSERT_EQ(r.lightLedger.size(), 1u);
        ledger[k] = r.lightLedger[0];
        const LightLedger exact = exactBallLedger(n, 0.2, glm::normalize(with.camera.target - with.camera.eye));
        std::printf("[stability] ior %.1f: booked reflected %.4f, turned back %.4f; exact refraction %.4f, %.4f of the %.4f "
                    "through the disc\n",
                    n, ledger[k].reflected, ledger[k].turnedBack, exact.reflected, exact.turnedBack, kPi * 0.2 * 0.2);
        EXPECT_NEAR(ledger[k].reflected, exact.reflected, 0.1 * exact.reflected) << n;
        EXPECT_NEAR(ledger[k].turnedBack, exact.turnedBack, 0.3 * exact.turnedBack) << n;
    }
    EXPECT_GT(ledger[1].reflected, 2.0 * ledger[0].reflected) << "index 4 reflects more";
}

// A glass ball (radius 0.2, centre 0.3 above the floor) of index 1.0001 .. 4: finite, no energy
// created over the focal region, and at most the Fresnel and turned-back losses lost.
namespace {
class BallIndex : public Stability, public ::testing::WithParamInterface<double> {};
}  // namespace

TEST_P(BallIndex, IndexContrastBallStaysFiniteAndBounded) {
    const double n = GetParam();
    const std::string obj = fmt::format(
        "material glass {{ ior {} }}\nobject ball {{ material glass  sphere {{ center 0 0.3 0  radius 0.2 }} }}\n", n);
    const std::string what = fmt::format("ior {}", n);
    // Index 4 reflects 36% at normal incidence on each face and turns much of the rest
    // back by total internal reflection: nearly everything it intercepts may leave.
    checkLens(renderer(), obj, 0.2, 0.0, kBallKeepOut, n > 2 ? 1.05 : 0.5, what.c_str(), nullptr, 32);
}

INSTANTIATE_TEST_SUITE_P(Stability, BallIndex, ::testing::Values(1.0001, 1.33, 2.4, 4.0),
                         [](const ::testing::TestParamInfo<double>& info) { return "Index" + test::numberName(info.param); });

// An air bubble inside a water ball (the inner index below its surroundings) and three nested
// media (1.33, 1.6, 2.0).
TEST_F(Stability, BubbleAndNestedMediaStayFiniteAndBounded) {
    checkLens(renderer(), R"(
material water { ior 1.33 }
material air { ior 1 }
object ball { material water  sphere { center 0 0.3 0  radius 0.2 } }
object bubble { material air  sphere { center 0.03 0.32 0  radius 0.09 } }
)",
              0.2, 0.0, kBallKeepOut, 0.5, "air bubble in water", nullptr, 32);
    checkLens(renderer(), R"(
material water { ior 1.33 }
material glass { ior 1.6 }
material diamondish { ior 2.0 }
object outer { material water  sphere { center 0 0.3 0  radius 0.2 } }
object middle { material glass  sphere { center 0 0.3 0  radius 0.13 } }
object core { material diamondish  sphere { center 0 0.3 0  radius 0.06 } }
)",
              0.2, 0.0, kBallKeepOut, 0.6, "nested 1.33/1.6/2.0", nullptr, 32);
}

// --- total internal reflection ----------------------------------------------------------------

// A right-angle prism (index 1.5) lit through one face: the light meets the hypotenuse at 45
// degrees, beyond the critical angle (41.8), and is reflected inside (light TIR). A slab seen at a grazing
// angle from inside (the camera in the glass) shows total internal reflection of view rays.
TEST_F(Stability, TotalInternalReflectionStaysFiniteAndBounded) {
    // The prism's cross-section is the right triangle (-0.1, 0.7), (0.1, 0.7), (0.1, 0.5), cut at
    // |z| <= 0.1: light enters the flat top head on and meets the hypotenuse from inside at 45
    // degrees; reflected, it leaves sideways, against the sweep, and is dropped.
    checkLens(renderer(), R"(
material glass { ior 1.5 }
object prism { material glass  intersect {
  plane { point 0 0.7 0  normal 0 1 0 }
  plane { point 0.1 0 0  normal 1 0 0 }
  plane { point 0 0.6 0  normal -0.70710678 -0.70710678 0 }
  plane { point 0 0 0.1  normal 0 0 1 }
  plane { point 0 0 -0.1  normal 0 0 -1 } } }
)",
              0.0, 0.2, glm::dvec4(0, 0.6, 0, 0.19), 1.05, "prism (light TIR)", nullptr, 32);
    checkLens(renderer(), "material glass { ior 2.4 }\nobject ball { material glass  sphere { center 0 0.3 0  radius 0.2 } }\n",
              0.2, 0.0, kBallKeepOut, 1.05, "ball 2.4 (light TIR near the rim)", nullptr, 32);

    // View TIR: the camera inside a glass slab (index 1.5) looks up at 70 degrees from the
    // normal, beyond the critical angle: every ray is reflected back down, none leaves.
    const ImageRGBA img = render(R"(
render { width 32 height 24 slices 24 }
camera { eye 0 0.2 0  target 1 0.56 0  up 0 1 0  fov 10 }
light { direction 0.5 -0.3 0  irradiance 1e-6 1e-6 1e-6 }
environment { radiance 1 1 1 }
bounds { min -1 -0.05 -1  max 3 1 1 }
material glass { ior 1.5 }
object slab { material glass  intersect { plane { point 0 0.4 0  normal 0 1 0 } plane { point 0 0 0  normal 0 -1 0 } } }
)");
    // Every ray ends inside the glass where it leaves the bounds, and sees the environment as it
    // is seen from inside glass: n^2 = 2.25 times brighter (radiance / n^2 is conserved), as the
    // reference renders it. Counted once per bounce, it was 16 times the environment before.
    const Stats s = stats(img);
    EXPECT_LE(s.hi, 2.25 * (1.0 + 1e-3)) << "brighter than the environment seen from inside glass";
    EXPECT_GE(s.hi, 2.25 * (1.0 - 1e-3)) << "the environment seen from inside glass is n^2 brighter";
}

// Radiance / n^2 is conserved along a ray. A white floor under 0.3 of water (n 1.33), lit at
// cos theta = 0.958 and seen straight down, is (1 - R(theta)) cos theta / pi in the water (the
// light enters with 1 - R(theta)) and leaves it with (1 - R0) / n^2; a camera inside the water
// looking straight up at an environment of 1 sees (1 - R0) n^2 of it, plus R0 of the environment
// reflected (the view pass's reflections show the environment), R0 = ((n - 1) / (n + 1))^2. The
// reference renders both with the n^2; without it the sweep was n^2 off in both.
TEST_F(Stability, RadianceCarriesNSquaredAcrossInterfaces) {
    auto scene = [](const char* camera, const char* light, double environment) {
        return fmt::format(R"(
render {{ width 8 height 8 slices 16 }}
camera {{ {}  fov 5 }}
light {{ {} }}
environment {{ radiance {} {} {} }}
bounds {{ min -0.5 -0.1 -0.5  max 0.5 1.5 0.5 }}
material water {{ ior 1.33  roughness 0.001 }}  # no highlight of the light in view
material white {{ albedo 1 1 1  schlick 1 }}
object water {{ material water  intersect {{ plane {{ point 0 0.3 0  normal 0 1 0 }}  plane {{ point 0 0 0  normal 0 -1 0 }} }} }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                           camera, light, environment, environment, environment);
    };
    const double n = 1.33, r0 = test::fresnel(1.0, 1.0, n), cosL = 1.0 / std::sqrt(1.09);
    const ImageRGBA below = render(scene("eye 0 1.4 0  target 0 0 0  up 0 0 -1", "direction 0.3 -1 0  irradiance 1 1 1", 0.0));
    // Looking up, the light must travel up too (from the viewer's hemisphere); the floor hides it.
    const ImageRGBA above = render(scene("eye 0 0.15 0  target 0 1 0  up 0 0 1", "direction 0 1 0.0001  irradiance 1 1 1", 1.0));
    const double floor = below.at(4, 4)[1], sky = above.at(4, 4)[1];
    const double floorExpected = (1 - test::fresnel(cosL, 1.0, n)) * cosL / kPi * (1 - r0) / (n * n);
    const double skyExpected = (1 - r0) * n * n + r0;
    std::printf("[stability] floor under water %.5f (expected %.5f), the sky from inside the water %.5f (expected %.5f)\n",
                floor, floorExpected, sky, skyExpected);
    EXPECT_NEAR(floor, floorExpected, 0.01 * floorExpected);
    EXPECT_NEAR(sky, skyExpected, 0.01 * skyExpected);
}

// --- grazing light ----------------------------------------------------------------------------

namespace {

std::string grazingScene(double deg) {
    const double a = glm::radians(deg);
    return fmt::format(R"(
render {{ width 32 height 24 slices 16 }}
camera {{ eye 0 3 0  target 0 0 0  up 0 0 -1  fov 30 }}
light {{ direction {} {} 0  irradiance 2 2 2 }}
bounds {{ min -1.5 -0.1 -1.5  max 1.5 0.5 1.5 }}
material white {{ albedo 1 1 1  schlick 1 }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                       std::sin(a), -std::cos(a));
}

class GrazingLightAngle : public Stability, public ::testing::WithParamInterface<double> {};

// Light across the view direction, or towards the camera.
struct RefusedLight {
    const char* name;
    const char* direction;
    const char* file;      // the scene's file name
    const char* says;      // in the message
    const char* accepted;  // the failure if it is not refused
};

class RefusedLightDirection : public ::testing::TestWithParam<RefusedLight> {};

}  // namespace

// A floor seen straight down, lit at 0, 60, 85 and 89.9 degrees from the camera's forward axis:
// radiance E cos(theta)/pi. Exactly perpendicular light is refused.
TEST_P(GrazingLightAngle, GrazingLightFollowsLambertOrIsRefused) {
    const double deg = GetParam();
    const ImageRGBA img = render(grazingScene(deg));
    const double expected = 2.0 * std::cos(glm::radians(deg)) / kPi;
    double worst = 0.0;
    for (int y = 4; y < img.height - 4; ++y)
        for (int x = 4; x < img.width - 4; ++x)
            worst = std::max(worst, std::abs(img.at(x, y)[1] - expected) / expected);
    std::printf("[stability] grazing %.1f deg: worst relative error %.2e\n", deg, worst);
    EXPECT_LT(worst, 0.02) << deg << " deg";
    EXPECT_LE(stats(img).hi, 2.0 / kPi * 1.001);
}

INSTANTIATE_TEST_SUITE_P(Stability, GrazingLightAngle, ::testing::Values(0.0, 60.0, 85.0, 89.9),
                         [](const ::testing::TestParamInfo<double>& info) {
                             return "At" + test::numberName(info.param) + "Degrees";
                         });

TEST_P(RefusedLightDirection, GrazingLightFollowsLambertOrIsRefused) {
    const RefusedLight& c = GetParam();
    try {
        std::string text = grazingScene(0.0);
        text.replace(text.find("direction ") + 10, text.find(" irradiance") - text.find("direction ") - 10, c.direction);
        parseScene(text, c.file);
        ADD_FAILURE() << c.accepted;
    } catch (const SceneError& e) {
        EXPECT_NE(std::string(e.what()).find(c.says), std::string::npos) << e.what();
    }
}

INSTANTIATE_TEST_SUITE_P(
    Stability, RefusedLightDirection,
    ::testing::Values(RefusedLight{"AcrossTheViewAlongX", "1 0 0", "perpendicular.scene",
                                   "light travels across the view direction", "light 1 0 0 across the view was accepted"},
                      RefusedLight{"AcrossTheViewAlongZ", "0 0 1", "perpendicular.scene",
                                   "light travels across the view direction", "light 0 0 1 across the view was accepted"},
                      RefusedLight{"TowardsTheCamera", "0 1 0", "behind.scene", "light travels towards the camera",
                                   "light towards the camera was accepted"}),
    test::NamedCase{});

// --- stiff absorption -------------------------------------------------------------------------

namespace {

// Seen straight down through an absorbing slab of thickness 0.3 onto a white floor lit straight
// down: radiance exp(-2 sigma d)/pi per channel. The planes are delta = 1.0/15 apart, and so is
// the light's step through the slab.
std::string absorbingSlab(glm::dvec3 sigma, double top, double bottom, int slices = 16, const std::string& perturb = "") {
    return fmt::format(R"(
render {{ width 16 height 16 slices {} }}
camera {{ eye 0 3 0.001  target 0 0 0  up 0 0 -1  fov 10 }}
light {{ direction 0 -1 0  irradiance 1 1 1 }}
bounds {{ min -0.8 -0.2 -0.8  max 0.8 0.8 0.8 }}
material tinted {{ ior 1  absorption {} {} {} }}
material white {{ albedo 1 1 1  schlick 1 }}
object slab {{ material tinted  intersect {{ plane {{ point 0 {} 0  normal 0 1 0 {} }}  plane {{ point 0 {} 0  normal 0 -1 0 }} }} }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                       slices, sigma.x, sigma.y, sigma.z, top, perturb, bottom);
}

constexpr double kSlabDelta = 1.0 / 15;

}  // namespace

// sigma * delta from 1e-6 to 1e4: the result follows exp(-sigma d), never negative or NaN. Each
// case gives sigma * delta per channel.
namespace {
class SigmaDelta : public Stability, public ::testing::WithParamInterface<glm::dvec3> {};
}  // namespace

TEST_P(SigmaDelta, StiffAbsorptionFollowsBeerLambert) {
    const double d = 0.3;
    const glm::dvec3 sd = GetParam();
    const glm::dvec3 sigma = sd / kSlabDelta;
    const ImageRGBA img = render(absorbingSlab(sigma, 0.5, 0.5 - d));
    const float* c = img.at(img.width / 2, img.height / 2);
    for (int k = 0; k < 3; ++k) {
        const double expected = std::exp(-2.0 * sigma[k] * d) / kPi;
        std::printf("[stability] sigma*delta %.0e: %.6e, expected %.6e\n", sd[k], c[k], expected);
        EXPECT_GE(c[k], 0.0f);
        EXPECT_NEAR(c[k], expected, 0.02 * expected + 1e-7) << "sigma*delta " << sd[k];
    }
}

INSTANTIATE_TEST_SUITE_P(Stability, SigmaDelta,
                         ::testing::Values(glm::dvec3(1e-6, 1e-4, 1e-2), glm::dvec3(0.1, 1.0, 3.0), glm::dvec3(10.0, 1e2, 1e4)),
                         [](const ::testing::TestParamInfo<glm::dvec3>& info) {
                             return "From" + test::numberName(info.param.x) + "To" + test::numberName(info.param.z);
                         });

// --- thin shells and sub-texel features -------------------------------------------------------

// An absorbing shell 0.2 delta thick is found and absorbs as exp(-2 sigma t), straddling a plane
// or between two planes, and so is one 0.3 delta thick over a probe off the planes and, where the
// crossings are solved for, one 0.1 delta thick between two probes. Where the slab is probed (light
// rays look for surfaces at four points per plane step, view rays at two) that one is stepped over
// by the view rays and the light (docs/method.md, "Thin features"): a documented limit, asserted
// here as it is.
TEST_F(Stability, ThinShellFoundBetweenPlanesAndBetweenProbes) {
    const double sigma = 0.5 / (0.2 * kSlabDelta);
    auto expected = [&](double thickness) { return std::exp(-2.0 * sigma * thickness) / kPi; };
    // Plane j lies at y = 0.8 - j delta; where the sweep probes (shapes with more perturbations
    // than its crossing search holds) the light's probes lie at quarters of delta between the
    // planes, the view rays' at halves.
    auto centre = [&](double j, double thickness, const std::string& perturb = "") {
        const double mid = 0.8 - j * kSlabDelta, half = 0.5 * thickness * kSlabDelta;
        const ImageRGBA img = render(absorbingSlab(glm::dvec3(sigma), mid + half, mid - half, 16, perturb));
        return double(img.at(img.width / 2, img.height / 2)[1]);
    };
    // Perturbations that change nothing (their spheres lie above the bounds), one more than the
    // search holds: the slab's top is probed.
    std::string probed;
    for (int k = 0; k <= gpu::SWEEP_SOLVED_PERTURBATIONS; ++k)
        probed += fmt::format(" perturb 0.1 sphere {{ center {} 3 0  radius 0.1 }}", 0.3 * k);
    const double straddle = centre(7.0, 0.2), between = centre(7.5, 0.2), thicker = centre(7.4, 0.3), sliver = centre(7.375, 0.1);
    const double probedThicker = centre(7.4, 0.3, probed), probedSliver = centre(7.375, 0.1, probed);
    std::printf("[stability] thin shell: 0.2 delta straddling a plane %.5f, between planes %.5f (exp(-2 sigma t)/pi = %.5f); "
                "0.3 delta off the planes %.5f (%.5f); 0.1 delta between probes %.5f (%.5f); probed: 0.3 delta %.5f, "
                "0.1 delta %.5f (open %.5f)\n",
                straddle, between, expected(0.2 * kSlabDelta), thicker, expected(0.3 * kSlabDelta), sliver,
                expected(0.1 * kSlabDelta), probedThicker, probedSliver, 1.0 / kPi);
    EXPECT_NEAR(straddle, expected(0.2 * kSlabDelta), 0.05 * expected(0.2 * kSlabDelta));
    EXPECT_NEAR(between, expected(0.2 * kSlabDelta), 0.05 * expected(0.2 * kSlabDelta));
    EXPECT_NEAR(thicker, expected(0.3 * kSlabDelta), 0.05 * expected(0.3 * kSlabDelta));
    EXPECT_NEAR(sliver, expected(0.1 * kSlabDelta), 0.05 * expected(0.1 * kSlabDelta)) << "solved crossings find any shell";
    EXPECT_NEAR(probedThicker, expected(0.3 * kSlabDelta), 0.05 * expected(0.3 * kSlabDelta));
    EXPECT_NEAR(probedSliver, 1.0 / kPi, 0.02 / kPi) << "a probed shell between two probes is now found: update docs/stability.md";
}

// An opaque ball of a third of a texel over the floor, and a glass shell thinner than a plane:
// finite, never brighter than the lit floor.
TEST_F(Stability, SubTexelFeaturesStayFinite) {
    const std::string base = R"(
render { width 32 height 24 slices 16 }
camera { eye 0 3 0  target 0 0 0  up 0 0 -1  fov 30 }
light { direction 0.2 -1 0  irradiance 2 2 2 }
bounds { min -1.5 -0.1 -1.5  max 1.5 0.8 1.5 }
material white { albedo 1 1 1  schlick 1 }
material black { albedo 0 0 0 }
material glass { ior 1.5 }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)";
    const ImageRGBA a = render(base + "object dot { material black  sphere { center 0.1 0.4 0.1  radius 0.02 } }\n");
    const ImageRGBA b = render(base + R"(object shell { material glass  subtract {
  sphere { center 0 0.4 0  radius 0.3 }  sphere { center 0 0.4 0  radius 0.295 } } }
)");
    const double lit = 2.0 / std::sqrt(1.04) / kPi;
    EXPECT_LE(stats(a).hi, lit * 1.02);
    EXPECT_LE(stats(b).hi, lit * 8.0) << "a thin glass shell focuses little";
}

// --- focal singularities ----------------------------------------------------------------------

// A ball lens (index 1.5, radius 0.2) whose focus f = n R / (2 (n - 1)) = 0.3 lies exactly on the
// floor, and a plano-convex paraboloid lens (focal length 2 f_p / (n - 1) = 0.5, onto the floor):
// the intensity at the focus is finite (and at least twice the open floor's: the light through
// the lens is gathered) and the power through the focal region is the power that entered less
// the Fresnel losses and the light turned back at the rim (measured; see docs/stability.md).
TEST_F(Stability, FocusOnTheFloorIsFiniteAndConservesPower) {
    double peakBall = 0.0, peakPara = 0.0;
    const double rb = checkLens(renderer(), "material glass { ior 1.5 }\nobject ball { material glass  sphere { center 0 0.3 0  radius 0.2 } }\n",
                                0.2, 0.0, kBallKeepOut, 0.5, "ball lens, focus on the floor", &peakBall);
    const double rp = checkLens(renderer(), R"(
material glass { ior 1.5 }
object lens { material glass  intersect { paraboloid { vertex 0 0.5 0  axis 0 1 0  focal 0.125 }
  plane { point 0 0.58 0  normal 0 1 0 } } }
)",
                                0.2, 0.0, glm::dvec4(0, 0.54, 0, 0.22), 0.5, "paraboloid lens, focus on the floor", &peakPara);
    EXPECT_GT(peakBall, 2.0 / kPi) << "no caustic";
    EXPECT_GT(peakPara, 2.0 / kPi) << "no caustic";
    (void)rb;
    (void)rp;
}

// --- degenerate and extreme geometry ----------------------------------------------------------

namespace {

// What the forward transport can deliver at most: a light texel holds at most the flux that
// enters the grid, E times the grid's area, so a receiver's radiance is at most
// albedo E (light texels) / pi, plus the environment.
double splatBound(const Scene& scene) {
    const SweepSize size = sweepSize(makeFrameParams(scene), packScene(scene));
    double e = 0.0;
    for (const Light& l : scene.lights) e += std::max({l.irradiance.x, l.irradiance.y, l.irradiance.z});
    const double env = std::max({scene.environment.x, scene.environment.y, scene.environment.z});
    return e * double(size.lightWidth) * double(size.lightHeight) / kPi + env + 1.0;
}

}  // namespace

// Every scene in tests/scenes/extreme: infinite shapes clipped by the bounds, coefficients from
// 1e-8 to 1e8, form factors of 1e20, a perturbation apart from its base, an object larger than
// the bounds, the camera inside an object and inside the bounds, objects behind the camera; and
// the grazing-light, stiff-absorption, field-of-view and 4096-plane cases as scene files.
namespace {
class ExtremeScene : public Stability, public ::testing::WithParamInterface<std::string> {};
const std::vector<std::string> kExtremeScenes = test::sceneFiles(std::string(CAUSTICA_SOURCE_DIR) + "/tests/scenes/extreme");
}  // namespace

TEST_P(ExtremeScene, ExtremeGeometryScenesStayFiniteAndBounded) {
    const std::filesystem::path path = GetParam();
    const Scene scene = loadScene(path.string());
    const ImageRGBA img = render(scene);
    const Stats s = stats(img);
    const double bound = splatBound(scene);
    std::printf("[stability] %s: radiance %.3g .. %.3g (bound %.3g)\n", path.filename().c_str(), s.lo, s.hi, bound);
    EXPECT_LT(s.hi, bound) << path;
}

INSTANTIATE_TEST_SUITE_P(Stability, ExtremeScene, ::testing::ValuesIn(kExtremeScenes), test::sceneFileName);

TEST(StabilityExtremeScenes, AtLeastSevenAreRendered) { EXPECT_GE(kExtremeScenes.size(), 7u); }

// --- sweep extremes ---------------------------------------------------------------------------

namespace {

// A glass ball over a floor at the given image size, planes and field of view.
std::string settingsScene(int w, int h, int slices, double fov) {
    return fmt::format(R"(
render {{ width {} height {} slices {} }}
camera {{ eye 0.3 2 1.5  target 0 0.2 0  up 0 1 0  fov {} }}
light {{ direction 0.2 -1 -0.3  irradiance 1 1 1 }}
bounds {{ min -1 -0.05 -1  max 1 1 1 }}
material white {{ albedo 1 1 1  schlick 1 }}
material glass {{ ior 1.5 }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
object ball {{ material glass  sphere {{ center 0 0.3 0  radius 0.25 }} }}
)",
                       w, h, slices, fov);
}

class Slices : public Stability, public ::testing::WithParamInterface<int> {};
class FieldOfView : public Stability, public ::testing::WithParamInterface<double> {};
class HugeImage : public Stability, public ::testing::WithParamInterface<int> {};

}  // namespace

// The ends of the sweep's settings: 1, 2 and 4096 planes (the first two rendered, the last
// rendered or refused), fields of view of 1 and 179 degrees, a 1 x 1 image, and 4096 x 4096 and
// 8192 x 8192 images (refused, or fitting the device).
TEST_P(Slices, SweepSettingExtremes) {
    const int slices = GetParam();
    try {
        const Scene s = parseScene(settingsScene(8, 6, slices, 40), "slices.scene");
        const ImageRGBA img = render(s);
        std::printf("[stability] %d slices: max %.3g\n", slices, stats(img).hi);
        EXPECT_LT(stats(img).hi, splatBound(s));
        // One plane, at the near face of the bounds, leaves no step to look for surfaces on:
        // only the environment (black here) is seen (docs/stability.md). Two planes, at the
        // bounds' faces, are one step, on which the view rays' probes find the floor, at the
        // latest where they leave the bounds through it.
        if (slices == 1) EXPECT_EQ(stats(img).hi, 0.0) << "objects now found with one plane: update docs";
        if (slices == 2) EXPECT_GT(stats(img).hi, 0.1) << "the floor not found between two planes";
    } catch (const SceneError& e) {
        std::printf("[stability] %d slices refused: %s\n", slices, e.what());
        EXPECT_NE(std::string(e.what()).find("slices"), std::string::npos) << e.what();
    }
}

INSTANTIATE_TEST_SUITE_P(Stability, Slices, ::testing::Values(1, 2, 4096), [](const ::testing::TestParamInfo<int>& info) {
    return std::to_string(info.param) + (info.param == 1 ? "Slice" : "Slices");
});

TEST_P(FieldOfView, SweepSettingExtremes) {
    const double fov = GetParam();
    const Scene s = parseScene(settingsScene(16, 12, 16, fov), "fov.scene");
    const ImageRGBA img = render(s);
    EXPECT_LT(stats(img).hi, splatBound(s)) << "fov " << fov;
}

INSTANTIATE_TEST_SUITE_P(Stability, FieldOfView, ::testing::Values(1.0, 179.0),
                         [](const ::testing::TestParamInfo<double>& info) { return "Fov" + test::numberName(info.param); });

// A 1 x 1 image.
TEST_F(Stability, SweepSettingExtremes) {
    const Scene s = parseScene(settingsScene(1, 1, 16, 40), "pixel.scene");
    const ImageRGBA img = render(s);
    EXPECT_EQ(img.width, 1);
    EXPECT_LT(stats(img).hi, splatBound(s));
}

// 4096 x 4096 (and the language's limit, 8192 x 8192): refused before anything is allocated
// when the device cannot hold it, naming the setting to lower; otherwise it fits (it is not
// rendered here: too slow on a CPU device).
TEST_P(HugeImage, SweepSettingExtremes) {
    const int size = GetParam();
    const Scene s = parseScene(settingsScene(size, size, 16, 40), "huge.scene");
    SweepSize sweep = sweepSize(makeFrameParams(s), packScene(s));
    fitReceiverDeposits(context(), sweep);  // as the renderer does: without them where they do not fit
    const MemoryEstimate m = estimateMemory(sweep);
    try {
        checkResources(context(), sweep);
        std::printf("[stability] %dx%d fits (%.2f GiB)\n", size, size, m.totalBytes() / double(1u << 30));
    } catch (const ResourceError& e) {
        std::printf("[stability] %dx%d refused (%.2f GiB): %s [%s]\n", size, size, m.totalBytes() / double(1u << 30),
                    e.what(), e.setting().c_str());
        EXPECT_FALSE(e.setting().empty());
        EXPECT_GT(std::string(e.what()).size(), 20u);
    }
}

INSTANTIATE_TEST_SUITE_P(Stability, HugeImage, ::testing::Values(4096, 8192), [](const ::testing::TestParamInfo<int>& info) {
    return std::to_string(info.param) + "x" + std::to_string(info.param);
});

// --- convergence in the number of planes ------------------------------------------------------

namespace {

double meanAbsDiff(const ImageRGBA& a, const ImageRGBA& b) {
    double sum = 0.0;
    int n = 0;
    for (std::size_t i = 0; i < a.pixels.size(); ++i) {
        if (i % 4 == 3) continue;
        sum += std::abs(double(a.pixels[i]) - double(b.pixels[i]));
        ++n;
    }
    return sum / n;
}

}  // namespace

// As the planes go 8 -> 16 -> 32 -> 64, the error against a 128-plane sweep falls or settles,
// never grows without bound: a glass slab under light at 40 degrees shadowing a rod (Snell
// displacement), and a glass ball focusing onto the floor. The order of convergence is printed.
// Case 0 is the slab, case 1 the ball.
namespace {
class ConvergenceScene : public Stability, public ::testing::WithParamInterface<int> {};
}  // namespace

TEST_P(ConvergenceScene, ErrorFallsAsPlanesGrow) {
    const int k = GetParam();
    const std::string slab = R"(
render { width 48 height 12 slices %d }
camera { eye 0.3 3 0  target 0.3 0 0  up 0 0 -1  fov 12 }
light { direction 0.64278761 -0.76604444 0  irradiance 1 1 1 }
bounds { min -1.2 -0.05 -0.6  max 1.2 1 0.6 }
material glass { ior 1.5 }
material white { albedo 1 1 1  schlick 1 }
object rod { material white  cylinder { center 0 0.8 0  axis 0 0 1  radius 0.03 } }
object slab { material glass  intersect { plane { point 0 0.4 0  normal 0 1 0 }  plane { point 0 0.1 0  normal 0 -1 0 } } }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)";
    const std::string ball = lensScene("material glass { ior 1.5 }\nobject ball { material glass  sphere { center 0 0.3 0  radius 0.2 } }\n",
                                       16, 32, 24);
    auto make = [&](int slices) {
        Scene s = parseScene(k == 0 ? std::string(slab).replace(slab.find("%d"), 2, std::to_string(slices)) : ball,
                             "conv.scene");
        s.render.slices = slices;
        return s;
    };
    const ImageRGBA ref = render(make(128));
    double errors[4];
    int i = 0;
    for (int slices : {8, 16, 32, 64}) errors[i++] = meanAbsDiff(render(make(slices)), ref);
    const char* name = k == 0 ? "slab (Snell)" : "ball lens";
    std::printf("[stability] %s, mean |error| vs 128 planes: 8 %.4g  16 %.4g  32 %.4g  64 %.4g; orders %.2f %.2f %.2f\n", name,
                errors[0], errors[1], errors[2], errors[3], std::log2(errors[0] / errors[1]),
                std::log2(errors[1] / errors[2]), std::log2(errors[2] / errors[3]));
    EXPECT_LT(errors[3], errors[0]) << name;
    // Settles: a shadow edge that moves by a pixel between counts may add a little, never more
    // than 1.5x the step before or 0.01 (3% of the lit floor's radiance).
    for (int j = 1; j < 4; ++j)
        EXPECT_LT(errors[j], std::max(1.5 * errors[j - 1], 0.01)) << name << " grows at step " << j;
}

INSTANTIATE_TEST_SUITE_P(Stability, ConvergenceScene, ::testing::Values(0, 1), [](const ::testing::TestParamInfo<int>& info) {
    return std::string(info.param == 0 ? "SlabSnell" : "BallLens");
});

namespace {

std::string referenceSlabScene() {
    return R"(
render { width 48 height 36 slices 64 }
camera { eye 1.1 0.5 0  target -0.7 0 0  up 0 1 0  fov 26 }
light { direction -0.64278761 -0.76604444 0  irradiance 1 1 1 }
bounds { min -1.2 -0.05 -0.6  max 1.2 1.5 0.6 }
material glass { ior 1.5 }
material white { albedo 1 1 1  schlick 1 }
object rod { material white  cylinder { center 0.2 1.25 0  axis 0 0 1  radius 0.1 } }
object slab { material glass  intersect { plane { point 0 0.9 0  normal 0 1 0 }  plane { point 0 0.7 0  normal 0 -1 0 } } }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)";
}

std::string referenceBallScene() {
    std::string ball = lensScene("material glass { ior 1.5 }\nobject ball { material glass  sphere { center 0 0.3 0  radius 0.2 } }\n",
                                 40, 48, 36);
    ball.replace(ball.find("light_scale 0.25"), 16, "light_scale 1");
    return ball;
}

struct ReferenceConvergenceCase {
    const char* name;  // of the test case
    const char* what;  // in the messages
    std::string (*text)();
    double maxRmse64, maxRelError64;
};

class ReferenceConvergence : public Stability, public ::testing::WithParamInterface<ReferenceConvergenceCase> {};

}  // namespace

// The same convergence against the reference renderer (docs/reference.md), over the pixels it
// covers: a glass slab above a floor, lit at 40 degrees, with a rod above it whose shadow the slab
// displaces (Snell), seen from under the slab; and the ball lens focusing onto the floor. As the
// planes go 8 -> 128 the error falls or settles, never growing by more than the reference's own
// noise (measured from a second seed) beyond half again the step before; at 64 planes the sweep is
// within the stated distance of the reference. The errors and orders are printed.
TEST_P(ReferenceConvergence, ErrorAgainstTheReferenceFallsAsPlanesGrow) {
    const ReferenceConvergenceCase& c = GetParam();
    Scene scene = parseScene(c.text(), "reference-convergence.scene");
    ReferenceRenderer& reference = referenceRenderer();
    const ImageRGBA truth = referenceImage(reference, scene);
    const ImageRGBA coverage = reference.lastCoverage();
    const double noise = compareImages(referenceImage(reference, scene, 2), truth, &coverage).rmse;
    double rmse[5], rel[5];
    const int counts[5] = {8, 16, 32, 64, 128};
    for (int i = 0; i < 5; ++i) {
        scene.render.slices = counts[i];
        const ImageMetrics m = compareImages(render(scene), truth, &coverage);
        ASSERT_GT(m.pixels, 1000u) << c.what;
        rmse[i] = m.rmse;
        rel[i] = m.meanRelError;
    }
    std::printf("[stability] %s, RMSE against the reference (its noise %.3g): 8 %.3g  16 %.3g  32 %.3g  64 %.3g  128 %.3g; "
                "mean rel. error %.3g %.3g %.3g %.3g %.3g; RMSE orders %.2f %.2f %.2f %.2f\n",
                c.what, noise, rmse[0], rmse[1], rmse[2], rmse[3], rmse[4], rel[0], rel[1], rel[2], rel[3], rel[4],
                std::log2(rmse[0] / rmse[1]), std::log2(rmse[1] / rmse[2]), std::log2(rmse[2] / rmse[3]),
                std::log2(rmse[3] / rmse[4]));
    // It falls, or it has settled by 8 planes (within a quarter of the reference's noise).
    EXPECT_LT(rmse[4], rmse[0] + 0.25 * noise) << c.what;
    for (int i = 1; i < 5; ++i)
        EXPECT_LT(rmse[i], 1.5 * rmse[i - 1] + noise) << c.what << " grows at " << counts[i] << " planes";
    EXPECT_LT(rmse[3], c.maxRmse64) << c.what;
    EXPECT_LT(rel[3], c.maxRelError64) << c.what;
}

// Bounds at 64 planes: measured 0.048 / 0.13 (slab: the shadow's penumbra and the light at the
// slab's edges) and 0.19 / 0.14 (ball: its focus is spread over about two texels, the
// reference's peak is ten times higher). Receivers that looked the light up on the plane
// before them had an RMSE of 0.053 and 0.27.
INSTANTIATE_TEST_SUITE_P(Stability, ReferenceConvergence,
                         ::testing::Values(ReferenceConvergenceCase{"SlabUnderLightAt40Degrees", "slab under light at 40 degrees",
                                                                    referenceSlabScene, 0.07, 0.2},
                                           ReferenceConvergenceCase{"BallLensFocus", "ball lens focus", referenceBallScene,
                                                                    0.25, 0.2}),
                         test::NamedCase{});

// A focus just above the floor: a ball lens (index 1.5) whose paraxial focus lies 0.05 above it
// (its marginal rays' nearer still), lit straight down. The light on the floor around the axis
// is what meets the floor (the deposits), not what plane j-1 cuts through the converging beam,
// so it does not change with the planes and stays near the reference's. Receivers that looked
// the light up on the plane before them had 1.41 and 1.05 times the reference's light over
// |x|, |z| <= 0.1 at 32 and 256 planes (the deposits: 0.91 and 0.92; the rest is the caustic
// spread over about two light texels, 0.03 each, beyond the square).
TEST_F(Stability, FocusJustAboveTheFloorIsTheLightThatMeetsIt) {
    std::string text = lensScene("material glass { ior 1.5 }\nobject ball { material glass  sphere { center 0 0.35 0  radius 0.2 } }\n",
                                 32);
    text.replace(text.find("light_scale 0.25"), 16, "light_scale 1");
    Scene scene = parseScene(text, "focus-above-floor.scene");
    const glm::dvec4 keepOut(0, 0.35, 0, 0.21);
    ReferenceRenderer& reference = referenceRenderer();
    const double truth = floorFlux(scene, referenceImage(reference, scene), 0.1, keepOut).flux;
    const int counts[2] = {32, 256};
    double flux[2];
    for (int k = 0; k < 2; ++k) {
        scene.render.slices = counts[k];
        const FloorFlux f = floorFlux(scene, render(scene), 0.1, keepOut);
        ASSERT_GT(f.pixels, 30);
        flux[k] = f.flux;
    }
    std::printf("[stability] focus just above the floor: light over |x|, |z| <= 0.1 at 32 and 256 planes %.4f %.4f, "
                "reference %.4f (ratios %.2f %.2f)\n",
                flux[0], flux[1], truth, flux[0] / truth, flux[1] / truth);
    EXPECT_NEAR(flux[1], flux[0], 0.05 * flux[0]) << "the light on the floor changes with the planes";
    for (int k = 0; k < 2; ++k) EXPECT_NEAR(flux[k], truth, 0.15 * truth) << counts[k] << " planes";
}

// The camera inside a water ellipsoid sees the floor through the water's surface: the light on
// that floor arrives refracted down through the water, converging, and a receiver that read the
// plane before it saw 0.77, 0.88, 0.84 and 0.79 of the reference's light at 16, 64, 256 and 1024
// planes (64 x 48). With the deposits it is 0.95 at every count; here, the image's mean at 16 and
// at 256 planes within 2 % of each other.
TEST_F(Stability, CameraInsideWaterDoesNotDependOnThePlanes) {
    Scene scene = loadScene(std::string(CAUSTICA_SOURCE_DIR) + "/tests/scenes/extreme/camera-inside-object.scene");
    scene.render.width = 64;
    scene.render.height = 48;
    double mean[2];
    const int counts[2] = {16, 256};
    for (int k = 0; k < 2; ++k) {
        scene.render.slices = counts[k];
        const ImageRGBA img = render(scene);
        double sum = 0.0;
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x) sum += luminance(img.at(x, y));
        mean[k] = sum / (img.width * img.height);
    }
    std::printf("[stability] camera inside water: mean %.4f at 16 planes, %.4f at 256\n", mean[0], mean[1]);
    EXPECT_GT(mean[0], 0.05);
    EXPECT_NEAR(mean[1], mean[0], 0.02 * mean[0]);
}

// Light focused inside glass, seen in a sharp highlight (Fig. 5a: roughness 0.03, its caustic
// near the back face): the light buffer there holds a large intensity and the mean of many
// directions. The highlight lobe widens to the light's spread and to the normal's turn across the
// pixel, and the inner highlight leaves the glass with 1/n^2, so the focus's energy is not put
// into single pixels: with the lobe evaluated at the mean direction alone one pixel held 189 at
// this size (the reference's brightest, with its noise, 30; RMSE 0.63), 2800 at 160 x 120; now
// about 9 (RMSE 0.29, docs/stability.md).
TEST_F(Stability, InnerHighlightAtAFocusStaysNearTheReference) {
    Scene scene = loadScene(std::string(CAUSTICA_SOURCE_DIR) + "/samples/fig5-perturbed.scene");
    scene.render.width = 128;
    scene.render.height = 96;
    scene.render.slices = 64;
    const ImageRGBA sweep = render(scene);
    ReferenceRenderer& reference = referenceRenderer();
    ReferenceOptions options;
    options.spp = 16;
    options.lightPathsPerPixel = 4;
    const ImageRGBA truth = reference.render(scene, options);
    const ImageRGBA coverage = reference.lastCoverage();
    const ImageMetrics m = compareImages(sweep, truth, &coverage);
    std::printf("[stability] Fig. 5a at 128 x 96, 64 planes: peak %.1f (reference %.1f), RMSE %.3f, mean rel. error %.3f\n",
                stats(sweep).hi, stats(truth).hi, m.rmse, m.meanRelError);
    EXPECT_LT(m.rmse, 0.45);
    EXPECT_LT(stats(sweep).hi, 40.0);
}

// Behind a focus the light spreads again. A glass ball (n 1.5, radius 0.4, paraxial focus 0.6
// from its centre) lit at 35 degrees from the camera's axis, before a white wall 1.1 behind it:
// the wall is well past the focus, where the true caustic is a wide dim disc that fills the ball's
// shadow (the reference's brightest pixel is 1.2 to 1.7 x the open wall). Each light ray keeps its
// own direction from plane to plane, so the rays that meet at the focus part behind it. A
// transport with one direction per texel merges them there and carries them on as a narrow beam:
// a spot many times brighter than the open wall, and the rest of the shadow dark.
TEST_F(Stability, LightSpreadsAgainBehindAFocus) {
    const Scene scene = parseScene(R"(
render { width 64 height 48 slices 128 light_scale 1 }
camera { eye 0 0 3  target 0 0 0  up 0 1 0  fov 40 }
light { direction -0.57357644 0 -0.81915204  irradiance 1 1 1 }
bounds { min -1.6 -1.2 -1.2  max 1.6 1.2 0.6 }
material glass { ior 1.5 }
material white { albedo 1 1 1  schlick 1 }
object ball { material glass  sphere { center 0 0 0  radius 0.4 } }
object wall { material white  plane { point 0 0 -1.1  normal 0 0 1 } }
)",
                                   "behind-the-focus.scene");
    const ImageRGBA sweep = render(scene);
    ReferenceRenderer& reference = referenceRenderer();
    const ImageRGBA truth = referenceImage(reference, scene);
    const ImageRGBA coverage = reference.lastCoverage();
    const double open = 0.81915204 / kPi;  // the open wall: E cos(35 degrees) / pi
    double sweepPeak = 0.0, truthPeak = 0.0, sweepSum = 0.0, truthSum = 0.0;
    int pixels = 0;
    for (int y = 0; y < sweep.height; ++y)
        for (int x = 0; x < sweep.width; ++x) {
            if (coverage.at(x, y)[0] < 0.5f) continue;  // the ball itself
            sweepPeak = std::max(sweepPeak, luminance(sweep.at(x, y)));
            truthPeak = std::max(truthPeak, luminance(truth.at(x, y)));
            sweepSum += luminance(sweep.at(x, y));
            truthSum += luminance(truth.at(x, y));
            ++pixels;
        }
    const ImageMetrics m = compareImages(sweep, truth, &coverage);
    std::printf("[stability] wall behind a ball lens's focus: peak %.3f (reference %.3f, open wall %.3f), mean %.4f "
                "(reference %.4f), RMSE %.4f over %d pixels\n",
                sweepPeak, truthPeak, open, sweepSum / pixels, truthSum / pixels, m.rmse, pixels);
    ASSERT_GT(pixels, 2000);
    EXPECT_LT(sweepPeak, 1.6 * open) << "the light stays concentrated behind the focus";
    EXPECT_NEAR(sweepSum / truthSum, 1.0, 0.08);
    EXPECT_LT(m.rmse, 0.05);
}

// Beer-Lambert through a slab does not depend on the planes: the light's crossing is bisected.
namespace {
class PlaneCount : public Stability, public ::testing::WithParamInterface<int> {};
}  // namespace

TEST_P(PlaneCount, AbsorptionIsExactAtEveryPlaneCount) {
    const glm::dvec3 sigma(0.5, 2.0, 8.0);
    const int slices = GetParam();
    const ImageRGBA img = render(absorbingSlab(sigma, 0.5, 0.2, slices));
    const float* c = img.at(img.width / 2, img.height / 2);
    double worst = 0.0;
    for (int k = 0; k < 3; ++k) {
        const double expected = std::exp(-2.0 * sigma[k] * 0.3) / kPi;
        worst = std::max(worst, std::abs(c[k] - expected) / expected);
    }
    std::printf("[stability] absorption, %d planes: worst relative error %.2e\n", slices, worst);
    EXPECT_LT(worst, 0.02) << slices << " planes";
}

INSTANTIATE_TEST_SUITE_P(Stability, PlaneCount, ::testing::Values(8, 16, 32, 64),
                         [](const ::testing::TestParamInfo<int>& info) { return std::to_string(info.param) + "Planes"; });

// The paper's gather transport (`gather 1`) at the same focus: its caustic gain is bounded by
// max_gain (64 by default), so no floor pixel exceeds max_gain E / pi.
TEST_F(Stability, GatherTransportFocusIsBoundedByMaxGain) {
    std::string text =
        lensScene("material glass { ior 1.5 }\nobject ball { material glass  sphere { center 0 0.3 0  radius 0.2 } }\n", 32);
    text.replace(text.find("light_scale 0.25"), 16, "light_scale 0.25  gather 1");
    const Scene scene = parseScene(text, "gather.scene");
    const ImageRGBA img = render(scene);
    const double peak = stats(img).hi;
    std::printf("[stability] gather transport, focus on the floor: peak %.3f, bound max_gain E/pi = %.3f\n", peak,
                scene.render.maxGain / kPi);
    EXPECT_LE(peak, scene.render.maxGain / kPi * 1.001);
}

// A floor whose inside within the bounds (here 0.05 deep) is thinner than the plane spacing
// (0.85 / 15 = 0.057) lies between the last two planes, and the last plane is at the bounds'
// face, where nothing is inside any object: the rays' probes between the planes find it, lit as
// when the bounds reach 0.2 below it.
TEST_F(Stability, FloorThinnerThanAPlaneWithinTheBoundsIsFound) {
    auto scene = [](double bottom) {
        return fmt::format(R"(
render {{ width 16 height 16 slices 16 }}
camera {{ eye 0 3 0.001  target 0 0 0  up 0 0 -1  fov 10 }}
light {{ direction 0 -1 0  irradiance 1 1 1 }}
bounds {{ min -0.8 {} -0.8  max 0.8 0.8 0.8 }}
material white {{ albedo 1 1 1  schlick 1 }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                           bottom);
    };
    const double thin = stats(render(scene(-0.05))).hi, found = stats(render(scene(-0.2))).hi;
    std::printf("[stability] floor 0.05 deep in the bounds: %.4f; 0.2 deep: %.4f (E/pi = %.4f)\n", thin, found, 1 / kPi);
    EXPECT_NEAR(thin, 1.0 / kPi, 1e-3) << "a floor thinner than a plane is missed";
    EXPECT_NEAR(found, 1.0 / kPi, 1e-3);
}

// --- participating media and graded index -----------------------------------------------------

namespace {

struct StiffMedium {
    const char* name;
    double scattering, g;
};

class StiffScattering : public Stability, public ::testing::WithParamInterface<StiffMedium> {};

}  // namespace

// Single scattering in a slab 0.3 thick (from above, the light at 30 degrees) at the ends of the
// scattering coefficient (1e-4 and 1e3 per metre: optically nothing and a slab whose first
// millimetre scatters all the light) and of the phase function's g (+-0.99): the sweep follows the
// closed form L = sigma_s p(l.v) E (1 - e^{-sigma_t d k}) / (sigma_t k cos a),
// k = 1 / cos(theta) + 1 / cos(a) (derived in tests/test_media.cpp), within 3 % at the middle of
// the image.
TEST_P(StiffScattering, SlabFollowsTheSingleScatteringClosedForm) {
    const StiffMedium& c = GetParam();
    const double deg = 30.0, d = 0.3, a = glm::radians(deg);
    const Scene scene = parseScene(fmt::format(R"(
render {{ width 24 height 24 slices 32 }}
camera {{ eye 0 3 0.001  target 0 0 0  up 0 0 -1  fov 8 }}
light {{ direction {} {} 0  irradiance 2 2 2 }}
bounds {{ min -0.8 -0.05 -0.8  max 0.8 0.8 0.8 }}
material slab {{ scattering {} {} {}  phase {} }}
object slab {{ material slab  intersect {{ plane {{ point 0 0.5 0  normal 0 1 0 }}  plane {{ point 0 {} 0  normal 0 -1 0 }} }} }}
)",
                                               std::sin(a), -std::cos(a), c.scattering, c.scattering, c.scattering, c.g,
                                               0.5 - d),
                                   "stiff-medium.scene");
    const ImageRGBA img = render(scene);
    double worst = 0.0;
    for (int y = 8; y < 16; ++y)
        for (int x = 8; x < 16; ++x) {
            const glm::dvec3 l(std::sin(a), -std::cos(a), 0.0), v = -pixelRay(scene, x, y).dir;
            const double k = 1.0 / std::cos(a) + 1.0 / v.y, s = c.scattering;
            const double want = s * shading::henyeyGreenstein(glm::dot(l, v), c.g) * 2.0 *
                                -std::expm1(-s * d * k) / (s * k * v.y);
            worst = std::max(worst, std::abs(img.at(x, y)[1] / want - 1.0));
        }
    std::printf("[stability] %s: single scattering within %.4f of the closed form\n", c.name, worst);
    EXPECT_LE(worst, 0.03) << c.name;
}

INSTANTIATE_TEST_SUITE_P(Stability, StiffScattering,
                         ::testing::Values(StiffMedium{"ThinForward", 1e-4, 0.99}, StiffMedium{"ThinBackward", 1e-4, -0.99},
                                           StiffMedium{"DenseForward", 1e3, 0.99}, StiffMedium{"DenseBackward", 1e3, -0.99},
                                           StiffMedium{"DenseIsotropic", 1e3, 0.0}),
                         [](const ::testing::TestParamInfo<StiffMedium>& info) { return std::string(info.param.name); });

// An index gradient of 0.5 per centimetre: a slab 2 cm thick whose index rises from 1.3 at its
// faces to 1.8 a centimetre in (a transfer function of F', the distance from the nearer face).
// Light at 45 degrees bends in it and leaves parallel to itself (n sin(theta) is kept across the
// layers), so the floor below gets the light's irradiance times the two faces' Fresnel
// transmission, E cos45 (1 - R)^2 / pi, with R at 1 -> 1.3 (the index does not jump inside).
TEST_F(Stability, SteepIndexGradientTransmitsTheFacesFresnelShare) {
    const double c45 = std::cos(glm::radians(45.0));
    const ImageRGBA img = render(R"(
render { width 24 height 24 slices 48 }
camera { eye 0 3 0.001  target 0 0 0  up 0 0 -1  fov 8 }
light { direction -0.70710678 -0.70710678 0  irradiance 2 2 2 }
bounds { min -0.8 -0.05 -0.8  max 0.8 0.4 0.8 }
material grin { ior 1.3  transfer { at 0 ior 1.3  at 0.01 ior 1.8 } }
material white { albedo 1 1 1  schlick 1 }
object slab { material grin  intersect { plane { point 0 0.32 0  normal 0 1 0 }  plane { point 0 0.3 0  normal 0 -1 0 } } }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)");
    const double r = test::fresnel(c45, 1.0, 1.3);
    const double want = 2.0 * c45 * (1.0 - r) * (1.0 - r) / kPi;
    double worst = 0.0;
    for (int y = 8; y < 16; ++y)
        for (int x = 8; x < 16; ++x) worst = std::max(worst, std::abs(img.at(x, y)[1] / want - 1.0));
    std::printf("[stability] index gradient 0.5 per cm: floor within %.4f of E cos45 (1 - R)^2 / pi\n", worst);
    EXPECT_LE(worst, 0.03);
}
