// The plane sweep against analytic answers: radiometry, shadows, caustics, Snell's law and
// Beer-Lambert, at small sizes on whatever Vulkan device the machine has (lavapipe in CI), with
// the validation layer on.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <tuple>

#include <fmt/format.h>

#include <caustica/dsl/parser.hpp>
#include <caustica/pack.hpp>
#include <caustica/renderer.hpp>

#include "optics_test.hpp"
#include "param_test.hpp"
#include "render_test.hpp"
#include "sweep_test.hpp"

using namespace caustica;
using caustica::test::fresnel;
using caustica::test::kPi;
using caustica::test::luminance;
using caustica::test::pixelRay;
using caustica::test::Ray;

namespace {


// One renderer for the suite (test::RenderTest): its pipelines are compiled once.
class SweepPhysics : public test::RenderTest {
protected:
    ImageRGBA render(const std::string& text) {
        Scene scene = parseScene(text, "test.scene");
        return render(scene);
    }
    ImageRGBA render(const Scene& scene) {
        RenderResult r = renderer().render(scene);
        for (float v : r.image.pixels) EXPECT_TRUE(std::isfinite(v)) << "non-finite pixel";
        return r.image;
    }
};


// Where a ray meets the plane y = height (a negative t when it does not).
double hitHeight(const Ray& ray, double height) { return (height - ray.origin.y) / ray.dir.y; }


std::string floorScene(double lightDeg, int slices = 16) {
    const double a = glm::radians(lightDeg);
    return fmt::format(R"(
render {{ width 64 height 48 slices {} }}
camera {{ eye 0 3 1.2  target 0 0 0  up 0 1 0  fov 30 }}
light {{ direction 0 {} {}  irradiance 2 2 2 }}
bounds {{ min -1.5 -0.1 -1.5  max 1.5 0.5 1.5 }}
material white {{ albedo 1 1 1  schlick 1 }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                       slices, -std::cos(a), -std::sin(a));
}

// Cases given by the light's angle from the normal, in degrees: "At30Degrees".
std::string lightAngleName(const ::testing::TestParamInfo<double>& info) {
    return "At" + test::numberName(info.param) + "Degrees";
}

}  // namespace

// A white Lambertian floor under a directional light of irradiance E has radiance E cos(theta)/pi.
namespace {
class LightAngle : public SweepPhysics, public ::testing::WithParamInterface<double> {};
}  // namespace

TEST_P(LightAngle, LambertianFloorRadiance) {
    const double deg = GetParam();
    const ImageRGBA img = render(floorScene(deg));
    const double expected = 2.0 * std::cos(glm::radians(deg)) / kPi;
    int checked = 0;
    for (int y = 8; y < img.height - 8; ++y)
        for (int x = 8; x < img.width - 8; ++x) {
            EXPECT_NEAR(img.at(x, y)[1], expected, 0.02 * expected) << deg << " deg at " << x << "," << y;
            ++checked;
        }
    EXPECT_GT(checked, 1000);
}

INSTANTIATE_TEST_SUITE_P(SweepPhysics, LightAngle, ::testing::Values(0.0, 30.0, 60.0), lightAngleName);

// An opaque white ball lit from the side, seen with its dark side: the lit side is
// albedo E cos(theta) / pi, the side facing away from the light is dark. The light's columns
// through the dark side meet the lit side first and hold its deposits (the deposits are kept by
// column), which must not light the dark side; and a column that passes the ball's outline (as
// the light sees it) and lands on the floor must not darken the lit side next to it.
TEST_F(SweepPhysics, OpaqueBallIsLitOnItsLitSideOnly) {
    const Scene scene = parseScene(R"(
render { width 96 height 72 slices 64 }
camera { eye 0 1.5 3  target 0 0.4 0  up 0 1 0  fov 35 }
light { direction 0.85 -0.5 -0.2  irradiance 2 2 2 }
bounds { min -2 -0.05 -2  max 2 1.5 2 }
environment { radiance 0 0 0 }
material white { albedo 0.8 0.8 0.8  schlick 1 }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
object ball { material white  sphere { center 0 0.5 0  radius 0.4 } }
)",
                                   "opaque-ball.scene");
    const ImageRGBA img = render(scene);
    const glm::dvec3 light = glm::normalize(glm::dvec3(0.85, -0.5, -0.2)), centre(0, 0.5, 0);
    double worstLit = 0.0, brightestDark = 0.0;
    int lit = 0, dark = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const Ray ray = pixelRay(scene, x, y);
            const glm::dvec3 oc = ray.origin - centre;
            const double b = glm::dot(oc, ray.dir), c = glm::dot(oc, oc) - 0.16;
            if (b * b - c < 0.0) continue;
            const glm::dvec3 n = glm::normalize(ray.origin + (-b - std::sqrt(b * b - c)) * ray.dir - centre);
            const double cosine = -glm::dot(n, light);
            if (cosine > 0.3) {
                const double expected = 0.8 * 2.0 * cosine / kPi;
                worstLit = std::max(worstLit, std::abs(img.at(x, y)[1] - expected) / expected);
                ++lit;
            } else if (cosine < -0.1) {
                brightestDark = std::max(brightestDark, double(img.at(x, y)[1]));
                ++dark;
            }
        }
    std::printf("[physics] opaque ball lit from the side: lit side worst relative error %.2g over %d pixels, dark side "
                "at most %.3g over %d\n", worstLit, lit, brightestDark, dark);
    EXPECT_GT(lit, 100);
    EXPECT_GT(dark, 100);
    EXPECT_LT(worstLit, 0.02);
    EXPECT_LT(brightestDark, 1e-3);
}

// Receivers beyond the deposits' slots (the first gpu::MAX_RECEIVER_SLOTS opaque objects inside
// the bounds) look the light up on the plane before them: a floor declared after nine small
// opaque balls (out of view, their shadows too) has no slot, one declared before them has;
// both are E cos(theta)/pi.
namespace {
class FloorOrder : public SweepPhysics, public ::testing::WithParamInterface<bool> {};
}  // namespace

TEST_P(FloorOrder, ReceiversBeyondTheDepositSlotsAreLitToo) {
    const bool floorFirst = GetParam();
    std::string balls;
    for (int i = 0; i < 9; ++i)
        balls += fmt::format("object ball{} {{ material white  sphere {{ center {} 0.3 -1.4  radius 0.03 }} }}\n", i,
                             -1.2 + 0.3 * i);
    const std::string base = floorScene(30.0);
    const std::string floor = "object floor { material white  plane { point 0 0 0  normal 0 1 0 } }\n";
    const std::string withoutFloor = base.substr(0, base.find("object floor"));
    const double expected = 2.0 * std::cos(glm::radians(30.0)) / kPi;
    const Scene scene = parseScene(withoutFloor + (floorFirst ? floor + balls : balls + floor), "slots.scene");
    const PackedScene packed = packScene(scene);
    ASSERT_EQ(packed.receiverSlots, gpu::MAX_RECEIVER_SLOTS);
    EXPECT_EQ(packed.objects[floorFirst ? 0 : 9].receiverSlot, floorFirst ? 1u : 0u);
    const ImageRGBA img = render(scene);
    double worst = 0.0;
    for (int y = 8; y < img.height - 8; ++y)
        for (int x = 8; x < img.width - 8; ++x)
            worst = std::max(worst, std::abs(img.at(x, y)[1] - expected) / expected);
    std::printf("[physics] floor %s the nine balls: worst relative error %.2g\n", floorFirst ? "before" : "after", worst);
    EXPECT_LT(worst, 0.02) << (floorFirst ? "with a slot" : "without a slot");
}

INSTANTIATE_TEST_SUITE_P(SweepPhysics, FloorOrder, ::testing::Values(true, false),
                         [](const ::testing::TestParamInfo<bool>& info) {
                             return std::string(info.param ? "FloorDeclaredBeforeTheBalls" : "FloorDeclaredAfterTheBalls");
                         });

// Deposits that do not fit the device are left out, the renderer says why, and the receivers look
// the light up instead. On lavapipe (maxStorageBufferRange 128 MiB) a light grid of about 2048 x
// 1536 texels fits the light flux buffer (24 bytes a texel) but not with one receiver's deposits
// as well; a device with a larger range renders with deposits. The floor is E cos/pi either way.
TEST_F(SweepPhysics, DepositsThatDoNotFitAreLeftOutAndSaidSo) {
    std::string text = floorScene(30.0, 2);
    text.replace(text.find("width 64 height 48"), 18, "width 512 height 384  light_scale 4");
    const Scene scene = parseScene(text, "big-grid.scene");
    const RenderResult r = renderer().render(scene);
    const double expected = 2.0 * std::cos(glm::radians(30.0)) / kPi;
    if (r.receiverSlots == 0) {
        EXPECT_NE(r.depositsLeftOut.find("maxStorageBufferRange"), std::string::npos) << r.depositsLeftOut;
    } else {
        EXPECT_TRUE(r.depositsLeftOut.empty()) << r.depositsLeftOut;
    }
    std::printf("[physics] a %ux%u light grid: %s\n", makeFrameParams(scene).lightWidth, makeFrameParams(scene).lightHeight,
                r.receiverSlots ? "with deposits" : r.depositsLeftOut.c_str());
    double worst = 0.0;
    for (int y = 64; y < r.image.height - 64; y += 8)
        for (int x = 64; x < r.image.width - 64; x += 8)
            worst = std::max(worst, std::abs(r.image.at(x, y)[1] - expected) / expected);
    EXPECT_LT(worst, 0.02);
}

// A floor seen from just above it, lit at 40 degrees, with light texels coarser than the floor's
// thickness inside the bounds (0.05): the texels just below it lie outside the bounds, where
// nothing is opaque, and hold the floor's shadow. The lookups at the floor must not take them for
// light of its lit side (they once darkened it in bands up to a third, changing with the depth of
// the planes against the texels). Every floor pixel: E cos 40 / pi.
namespace {
class LightScale : public SweepPhysics, public ::testing::WithParamInterface<double> {};
}  // namespace

TEST_P(LightScale, FloorSeenAtGrazingViewIsEvenAtACoarseLightGrid) {
    const double lightScale = GetParam();
    const Scene scene = parseScene(fmt::format(R"(
render {{ width 48 height 36 slices 64  light_scale {} }}
camera {{ eye 1.1 0.5 0  target -0.7 0 0  up 0 1 0  fov 26 }}
light {{ direction -0.64278761 -0.76604444 0  irradiance 1 1 1 }}
bounds {{ min -1.2 -0.05 -0.6  max 1.2 1.5 0.6 }}
material white {{ albedo 1 1 1  schlick 1 }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                                               lightScale),
                                   "grazing-floor.scene");
    const ImageRGBA img = render(scene);
    const double expected = 0.76604444 / kPi;
    int checked = 0;
    double worst = 0.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const Ray ray = pixelRay(scene, x, y);
            if (ray.dir.y >= 0.0) continue;
            const glm::dvec3 p = ray.origin - ray.dir * (ray.origin.y / ray.dir.y);
            // Well inside the bounds (a pixel's footprint from their edges).
            if (std::abs(p.x) > 1.1 || std::abs(p.z) > 0.5) continue;
            const double rel = std::abs(luminance(img.at(x, y)) - expected) / expected;
            worst = std::max(worst, rel);
            EXPECT_LT(rel, 0.01) << "light_scale " << lightScale << " at " << x << "," << y;
            ++checked;
        }
    std::printf("[physics] floor at a grazing view, light_scale %.2f: worst relative error %.2g over %d pixels\n",
                lightScale, worst, checked);
    EXPECT_GT(checked, 500);
}

INSTANTIATE_TEST_SUITE_P(SweepPhysics, LightScale, ::testing::Values(0.25, 0.5, 2.0),
                         [](const ::testing::TestParamInfo<double>& info) { return "LightScale" + test::numberName(info.param); });

// Several lights: one light sweep each, summed. Two lights at 0 and 50 degrees give
// (E1 cos 0 + E2 cos 50) / pi on a white Lambertian floor, per channel.
TEST_F(SweepPhysics, SeveralLightsAddUp) {
    const double a = glm::radians(50.0);
    const std::string text = fmt::format(R"(
render {{ width 48 height 36 slices 12 }}
camera {{ eye 0 3 1.2  target 0 0 0  up 0 1 0  fov 30 }}
light {{ direction 0 -1 0  irradiance 1 0.5 0.25 }}
light {{ direction 0 {} {}  irradiance 0.5 1 2 }}
bounds {{ min -1.5 -0.1 -1.5  max 1.5 0.5 1.5 }}
material white {{ albedo 1 1 1  schlick 1 }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                                         -std::cos(a), -std::sin(a));
    const ImageRGBA img = render(text);
    const glm::dvec3 e1(1, 0.5, 0.25), e2(0.5, 1, 2);
    const glm::dvec3 expected = (e1 + e2 * std::cos(a)) / kPi;
    const float* p = img.at(img.width / 2, img.height / 2);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(p[c], expected[c], 0.02 * expected[c]) << "channel " << c;
}

// An opaque sphere casts the analytic shadow: every floor pixel's light is blocked exactly when
// the line from its floor point towards the light meets the sphere, up to the pixels at the rim.
TEST_F(SweepPhysics, OpaqueSphereShadowMatchesAnalyticShadow) {
    const glm::dvec3 centre(0.1, 0.5, -0.1);
    const double radius = 0.25;
    const glm::dvec3 light = glm::normalize(glm::dvec3(0.35, -1.0, -0.2));
    const std::string text = fmt::format(R"(
render {{ width 96 height 72 slices 32 }}
camera {{ eye 0 3.2 1.6  target 0.15 0 -0.15  up 0 1 0  fov 32 }}
light {{ direction {} {} {}  irradiance 1 1 1 }}
bounds {{ min -1.5 -0.1 -1.5  max 1.5 1 1.5 }}
material white {{ albedo 1 1 1  schlick 1 }}
material dark {{ albedo 0.2 0.2 0.2  schlick 1 }}
object ball {{ material dark  sphere {{ center {} {} {}  radius {} }} }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                                         light.x, light.y, light.z, centre.x, centre.y, centre.z, radius);
    const Scene scene = parseScene(text, "shadow.scene");
    const ImageRGBA img = render(scene);
    const double lit = -light.y / kPi;

    auto rayHitsSphere = [&](glm::dvec3 o, glm::dvec3 d) {
        const glm::dvec3 oc = o - centre;
        const double b = glm::dot(oc, d), c = glm::dot(oc, oc) - radius * radius;
        const double disc = b * b - c;
        return disc >= 0.0 && -b + std::sqrt(disc) > 0.0;
    };
    const int w = img.width, h = img.height;
    std::vector<int> analytic(std::size_t(w * h), -1);  // -1: not a visible floor pixel
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const Ray ray = pixelRay(scene, x, y);
            if (rayHitsSphere(ray.origin, ray.dir)) continue;
            const double t = hitHeight(ray, 0.0);
            const glm::dvec3 p = ray.origin + t * ray.dir;
            if (t <= 0 || std::abs(p.x) > 1.4 || std::abs(p.z) > 1.4) continue;
            analytic[std::size_t(y * w + x)] = rayHitsSphere(p, -light) ? 1 : 0;
        }
    int shadowPixels = 0, mismatches = 0, farMismatches = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int a = analytic[std::size_t(y * w + x)];
            if (a < 0) continue;
            shadowPixels += a;
            const int measured = img.at(x, y)[0] < 0.5 * lit ? 1 : 0;
            if (measured == a) continue;
            ++mismatches;
            // Allowed only within two pixels of the analytic shadow's edge.
            bool nearEdge = false;
            for (int dy = -2; dy <= 2 && !nearEdge; ++dy)
                for (int dx = -2; dx <= 2 && !nearEdge; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
                    const int b = analytic[std::size_t(yy * w + xx)];
                    nearEdge = b >= 0 && b != a;
                }
            if (!nearEdge) ++farMismatches;
        }
    EXPECT_GT(shadowPixels, 80);  // the shadow is really in view
    EXPECT_EQ(farMismatches, 0) << mismatches << " mismatched pixels";
    EXPECT_LT(mismatches, shadowPixels / 4);
}

namespace {

// A glass ball under light at 45 degrees, seen from above and to the side so that the camera
// sees its shadow and caustic on the floor beside it, not through it.
std::string ballScene(double ior, double height, int size = 96, int slices = 64, bool ball = true, double fov = 26) {
    std::string s = fmt::format(R"(
render {{ width {} height {} slices {} }}
camera {{ eye 1.2 3 0.001  target 0.5 0 0  up 0 1 0  fov {} }}
light {{ direction 0.70710678 -0.70710678 0  irradiance 1 1 1 }}
bounds {{ min -0.8 -0.05 -0.8  max 1.5 1 0.8 }}
material white {{ albedo 1 1 1  schlick 1 }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                                size, size, slices, fov);
    if (ball)
        s += fmt::format("material glass {{ ior {} }}\nobject ball {{ material glass  sphere {{ center 0 {} 0  radius 0.25 }} }}\n",
                         ior, height);
    return s;
}

constexpr double kBallRadius = 0.25;

// Floor point seen by pixel (x, y), or false where the ray meets the ball or misses the floor.
bool floorPoint(const Scene& s, int x, int y, double ballHeight, glm::dvec3& p, double* area = nullptr) {
    const Ray ray = pixelRay(s, x, y);
    const glm::dvec3 oc = ray.origin - glm::dvec3(0, ballHeight, 0);
    const double b = glm::dot(oc, ray.dir), c = glm::dot(oc, oc) - kBallRadius * kBallRadius;
    if (b * b - c >= 0.0) return false;
    const double t = hitHeight(ray, 0.0);
    if (t <= 0.0) return false;
    p = ray.origin + t * ray.dir;
    if (area) {  // the pixel's footprint on the floor
        const glm::dvec3 f = glm::normalize(s.camera.target - s.camera.eye);
        const double side = 2.0 * std::tan(glm::radians(s.camera.fov) * 0.5) / s.render.height;
        const double cosAxis = glm::dot(ray.dir, f);
        *area = side * side * cosAxis * cosAxis * cosAxis * t * t / std::abs(ray.dir.y);
    }
    return true;
}

}  // namespace

// A one-pixel image still resolves a shadow: its one ray sees the floor in the middle of an opaque
// ball's shadow, dark, or the lit floor beside it. The light grid follows the image's size, so
// without its minimum size a 1 x 1 image would have 2 x 2 light texels over the whole bounds and
// the shadow smeared over them.
TEST_F(SweepPhysics, OnePixelImageResolvesAShadow) {
    auto pixel = [&](const char* target) {
        const ImageRGBA img = render(fmt::format(R"(
render {{ width 1 height 1 slices 16 }}
camera {{ eye 1.2 0.6 0  target {}  up 0 1 0  fov 20 }}
light {{ direction 0 -1 0  irradiance 1 1 1 }}
bounds {{ min -1 -0.05 -1  max 1 1 1 }}
material white {{ albedo 1 1 1  schlick 1 }}
material dark {{ albedo 0.2 0.2 0.2  schlick 1 }}
object ball {{ material dark  sphere {{ center 0 0.5 0  radius 0.3 }} }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                                                 target));
        return double(img.at(0, 0)[1]);
    };
    const double lit = 1.0 / kPi;
    EXPECT_LT(pixel("0 0 0"), 0.25 * lit);  // the middle of the shadow (radius 0.3, two light texels)
    EXPECT_NEAR(pixel("0.6 0 0.6"), lit, 0.02 * lit);  // the floor 0.85 from it
}

// A glass sphere focuses light: a caustic brighter than the unshadowed floor inside a shadow
// darker than it. Ball lens: focal length f = n R / (2 (n - 1)) from the centre; here the floor
// lies at the focus along the light (height f cos 45).
TEST_F(SweepPhysics, GlassSphereFocusesACausticInsideItsShadow) {
    const double n = 1.2, f = n * kBallRadius / (2 * (n - 1)), h = f * std::cos(glm::radians(45.0));
    const Scene scene = parseScene(ballScene(n, h), "ball.scene");
    const ImageRGBA img = render(scene);
    const double lit = std::cos(glm::radians(45.0)) / kPi;
    double peak = 0.0, ring = 0.0;
    int ringPixels = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            glm::dvec3 p;
            if (!floorPoint(scene, x, y, h, p)) continue;
            // The shadow is the ball's outline cast along the light: an ellipse around (h, 0, 0)
            // with half-axes R / cos 45 along x and R along z.
            const double u = (p.x - h) * std::cos(glm::radians(45.0)) / kBallRadius, v = p.z / kBallRadius;
            const double r = std::hypot(u, v);
            const double l = luminance(img.at(x, y));
            if (r < 0.15) peak = std::max(peak, l);
            if (r > 0.5 && r < 0.85) {
                ring += l;
                ++ringPixels;
            }
        }
    EXPECT_GT(peak, 5.0 * lit) << "no caustic at the focus";
    ASSERT_GT(ringPixels, 50);
    EXPECT_LT(ring / ringPixels, 0.5 * lit) << "no shadow around the caustic";
}

// The ball of index n at `centre`, lit by irradiance 1 along `light`, traced exactly over its
// cross-section (samples x samples rays; Snell and Fresnel at both surfaces): calls
// ray(p2, d1, d2, power) for each ray with its exit point p2, its directions inside (d1) and
// after (d2), and its power.
template <class F>
void traceBall(double n, const glm::dvec3& centre, const glm::dvec3& light, int samples, F&& ray) {
    const glm::dvec3 e1 = glm::normalize(glm::cross(light, glm::dvec3(0, 0, 1))), e2 = glm::cross(light, e1);
    const double cell = 2.0 * kBallRadius / samples;
    for (int i = 0; i < samples; ++i)
        for (int j = 0; j < samples; ++j) {
            const double a = (i + 0.5) * cell - kBallRadius, b = (j + 0.5) * cell - kBallRadius;
            if (a * a + b * b >= kBallRadius * kBallRadius) continue;
            const glm::dvec3 start = centre + a * e1 + b * e2 - 2.0 * light;
            const glm::dvec3 oc = start - centre;
            const double bq = glm::dot(oc, light), cq = glm::dot(oc, oc) - kBallRadius * kBallRadius;
            const glm::dvec3 p1 = start + (-bq - std::sqrt(bq * bq - cq)) * light;
            const glm::dvec3 n1 = glm::normalize(p1 - centre);
            const double t1 = 1.0 - fresnel(-glm::dot(light, n1), 1.0, n);
            const glm::dvec3 d1 = glm::refract(light, n1, 1.0 / n);
            const glm::dvec3 p2 = p1 + (-2.0 * glm::dot(p1 - centre, d1)) * d1;  // the chord
            const glm::dvec3 n2 = glm::normalize(centre - p2);                    // facing d1
            const double t2 = 1.0 - fresnel(-glm::dot(d1, n2), n, 1.0);
            const glm::dvec3 d2 = glm::refract(d1, n2, n);
            ray(p2, d1, d2, t1 * t2 * cell * cell);
        }
}

// The brightest irradiance that the light through the ball brings to the floor, averaged over
// squares of side `cell` (the largest over four grids of them, offset by half a square).
double tracedFloorPeak(double n, double height, const glm::dvec3& light, double cell) {
    std::map<std::tuple<int, int, int>, double> bins;
    traceBall(n, glm::dvec3(0, height, 0), light, 300, [&](const glm::dvec3& p2, const glm::dvec3&, const glm::dvec3& d2, double power) {
        if (d2.y >= 0.0) return;
        const glm::dvec3 q = p2 + (-p2.y / d2.y) * d2;
        for (int g = 0; g < 4; ++g) {
            const double ox = (g & 1) * 0.5 * cell, oz = (g >> 1) * 0.5 * cell;
            bins[{g, int(std::floor((q.x + ox) / cell)), int(std::floor((q.z + oz) / cell))}] += power;
        }
    });
    double peak = 0.0;
    for (const auto& [key, power] : bins) peak = std::max(peak, power / (cell * cell));
    return peak;
}

// As the index grows the focus moves towards the ball (f = n R / (2 (n - 1)) for paraxial rays).
// The ball's spherical aberration brings its marginal rays to a focus nearer the ball, so the
// height at which the floor's caustic is brightest depends on how finely the floor is resolved:
// at the light grid's texel it is that of the exact trace, averaged over squares of a texel
// (within one step of the scan), and it lies below the paraxial f cos 45 (the light arrives at
// 45 degrees).
TEST_F(SweepPhysics, CausticFocusFollowsTheBallLensFormula) {
    double best[2] = {0, 0}, traced[2] = {0, 0};
    const double indices[2] = {1.2, 1.3};
    const glm::dvec3 light = glm::normalize(glm::dvec3(1, -1, 0));
    for (int k = 0; k < 2; ++k) {
        double bestPeak = 0.0, bestTraced = 0.0;
        for (double h = 0.30; h < 0.66; h += 0.05) {
            const Scene scene = parseScene(ballScene(indices[k], h, 64, 40), "ball.scene");
            const ImageRGBA img = render(scene);
            double peak = 0.0;
            for (int y = 0; y < img.height; ++y)
                for (int x = 0; x < img.width; ++x) {
                    glm::dvec3 p;
                    if (floorPoint(scene, x, y, h, p)) peak = std::max(peak, luminance(img.at(x, y)));
                }
            if (peak > bestPeak) {
                bestPeak = peak;
                best[k] = h;
            }
            const double exact = tracedFloorPeak(indices[k], h, light, makeFrameParams(scene).lightTexel.x);
            if (exact > bestTraced) {
                bestTraced = exact;
                traced[k] = h;
            }
        }
    }
    for (int k = 0; k < 2; ++k) {
        const double n = indices[k];
        const double paraxial = n * kBallRadius / (2 * (n - 1)) * std::cos(glm::radians(45.0));
        std::printf("[physics] ball lens of index %.1f: brightest caustic at height %.2f, traced %.2f, paraxial %.2f\n", n,
                    best[k], traced[k], paraxial);
        EXPECT_NEAR(best[k], traced[k], 0.051) << "ior " << n;
        EXPECT_LT(best[k], paraxial + 0.051) << "ior " << n;
    }
    EXPECT_LT(best[1], best[0]);
}

// The caustic's energy is the energy that entered the lens. Over a floor region holding the whole
// shadow, the flux with the ball must equal the flux without it, less the light the ball
// intercepts, plus the light it transmits into the region — computed here by tracing the ball
// exactly (Snell and Fresnel at both surfaces). Light that the ball turns back against the sweep
// (towards the camera) cannot be followed by the method; it is counted apart.
TEST_F(SweepPhysics, CausticConservesEnergy) {
    const double n = 1.5, h = 0.5;
    const glm::dvec3 centre(0, h, 0), light = glm::normalize(glm::dvec3(1, -1, 0));
    auto inRegion = [](const glm::dvec3& p) { return p.x >= 0.12 && p.x <= 1.45 && std::abs(p.z) <= 0.75; };

    double flux[2] = {0, 0};
    Scene scene;
    for (int k = 0; k < 2; ++k) {
        scene = parseScene(ballScene(n, h, 96, 64, k == 0, 44), "ball.scene");
        const ImageRGBA img = render(scene);
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x) {
                glm::dvec3 p;
                double area = 0.0;
                // Ray tests use the ball in both renders, so both sum over the same floor.
                if (!floorPoint(scene, x, y, h, p, &area) || !inRegion(p)) continue;
                flux[k] += kPi * luminance(img.at(x, y)) * area;
            }
    }
    ASSERT_GT(flux[1], 0.1);

    // The ball, traced exactly over its cross-section (irradiance 1).
    const glm::dvec3 forward = glm::normalize(scene.camera.target - scene.camera.eye);
    const int samples = 400;
    const double dA = (2.0 * kBallRadius / samples) * (2.0 * kBallRadius / samples);
    double intercepted = 0.0, arriving = 0.0, turnedBack = 0.0;
    traceBall(n, centre, light, samples, [&](const glm::dvec3& p2, const glm::dvec3& d1, const glm::dvec3& d2, double power) {
        intercepted += dA;
        if (glm::dot(d1, forward) <= 1e-3 || glm::dot(d2, forward) <= 1e-3) {
            turnedBack += power;
            return;
        }
        if (d2.y < 0.0 && inRegion(p2 + (-p2.y / d2.y) * d2)) arriving += power;
    });
    const double expected = (flux[1] - intercepted + arriving) / flux[1];
    const double ratio = flux[0] / flux[1];
    // Nothing is created; what is lost (near the rim, where the smoothed index bends the light
    // over a band a few texels wide) stays within the documented bound (docs/method.md).
    EXPECT_LT(ratio, expected + 0.01) << "intercepted " << intercepted << ", arriving " << arriving
                                      << ", turned back " << turnedBack << " of region flux " << flux[1];
    EXPECT_GT(ratio, expected - 0.07) << "intercepted " << intercepted << ", arriving " << arriving;
    EXPECT_LT(turnedBack, 0.25 * intercepted);
}

// A glass object of index 1 without absorption changes nothing.
TEST_F(SweepPhysics, IndexOneGlassIsInvisible) {
    const std::string base = R"(
render { width 64 height 48 slices 24 }
camera { eye 0.3 1.5 2.2  target 0 0.3 0  up 0 1 0  fov 40 }
light { direction -0.2 -1 -0.4  irradiance 2 2 2 }
environment { radiance 0.1 0.2 0.3 }
bounds { min -1 -0.1 -1  max 1 1 1 }
material white { albedo 0.8 0.8 0.8  schlick 0.5 }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)";
    const std::string withGlass = base + R"(
material air { ior 1  roughness 0.1 }
object ghost { material air  ellipsoid { center 0 0.4 0  radii 0.4 0.3 0.3
  perturb 0.5 sphere { center 0.2 0.5 0  radius 0.2 } } }
)";
    const ImageRGBA a = render(base), b = render(withGlass);
    double maxDiff = 0.0, mean = 0.0;
    for (std::size_t i = 0; i < a.pixels.size(); ++i) {
        maxDiff = std::max(maxDiff, double(std::abs(a.pixels[i] - b.pixels[i])));
        mean += a.pixels[i];
    }
    mean /= double(a.pixels.size());
    EXPECT_LT(maxDiff, 1e-3 * std::max(mean, 1e-3)) << "mean " << mean;
}

// A slab of glass displaces a beam by t (tan(a) - tan(b)), sin(a) = n sin(b): the shadow of a thin
// opaque rod above the slab lands where Snell's law puts it.
namespace {
class SlabLightAngle : public SweepPhysics, public ::testing::WithParamInterface<double> {};
}  // namespace

TEST_P(SlabLightAngle, SlabDisplacesLightAsSnellsLawPredicts) {
    const double n = 1.5, top = 0.4, bottom = 0.1, rodHeight = 0.8;
    const double deg = GetParam();
    const double a = glm::radians(deg);
    const double b = std::asin(std::sin(a) / n);
    const double expected = (rodHeight - top) * std::tan(a) + (top - bottom) * std::tan(b) + bottom * std::tan(a);
    const std::string text = fmt::format(R"(
render {{ width 128 height 32 slices 40 }}
camera {{ eye {} 3 0  target {} 0 0  up 0 0 -1  fov 12 }}
light {{ direction {} {} 0  irradiance 1 1 1 }}
bounds {{ min -1.2 -0.05 -0.6  max 1.2 1 0.6 }}
material glass {{ ior {} }}
material white {{ albedo 1 1 1  schlick 1 }}
object rod {{ material white  cylinder {{ center 0 {} 0  axis 0 0 1  radius 0.02 }} }}
object slab {{ material glass  intersect {{ plane {{ point 0 {} 0  normal 0 1 0 }}  plane {{ point 0 {} 0  normal 0 -1 0 }} }} }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                                         expected, expected, std::sin(a), -std::cos(a), n, rodHeight, top, bottom);
    const Scene scene = parseScene(text, "slab.scene");
    const ImageRGBA img = render(scene);
    // Each pixel of the middle row looks straight down through the slab: trace it to the floor.
    const int y = img.height / 2;
    double lit = 0.0;
    for (int x = img.width / 8; x < img.width * 7 / 8; ++x) lit = std::max(lit, luminance(img.at(x, y)));
    double sum = 0.0, weight = 0.0;
    for (int x = 0; x < img.width; ++x) {
        Ray ray = pixelRay(scene, x, y);
        // Pixels that see the rod itself are not floor.
        if (std::abs(ray.origin.x + hitHeight(ray, rodHeight) * ray.dir.x) < 0.03) continue;
        // Refract through the slab's two faces (exact, like the view pass).
        const double t1 = hitHeight(ray, top);
        glm::dvec3 p = ray.origin + t1 * ray.dir;
        glm::dvec3 d = glm::refract(ray.dir, glm::dvec3(0, 1, 0), 1.0 / n);
        p += hitHeight({p, d}, bottom) * d;
        d = glm::refract(d, glm::dvec3(0, 1, 0), n);
        p += hitHeight({p, d}, 0.0) * d;
        if (std::abs(p.x) > 1.1) continue;  // beyond the bounds there is no floor
        const double dark = std::max(0.0, 1.0 - luminance(img.at(x, y)) / lit);
        if (dark < 0.3) continue;
        sum += dark * p.x;
        weight += dark;
    }
    ASSERT_GT(weight, 0.5) << deg << " deg: no shadow found";
    const double measured = sum / weight;
    const double pixel = 2.0 * 3.0 * std::tan(glm::radians(6.0)) * 4.0 / img.width;  // floor width per pixel
    EXPECT_NEAR(measured, expected, 2.0 * pixel) << deg << " deg; without refraction it would be at "
                                                 << rodHeight * std::tan(a);
}

INSTANTIATE_TEST_SUITE_P(SweepPhysics, SlabLightAngle, ::testing::Values(20.0, 35.0, 50.0), lightAngleName);

// Absorbing media darken transmitted light as exp(-sigma d) per channel.
TEST_F(SweepPhysics, AbsorptionFollowsBeerLambert) {
    const glm::dvec3 sigma(0.5, 2.0, 4.0);
    const double thickness = 0.3;
    const std::string text = fmt::format(R"(
render {{ width 32 height 32 slices 40 }}
camera {{ eye 0 3 0.001  target 0 0 0  up 0 0 -1  fov 10 }}
light {{ direction 0 -1 0  irradiance 1 1 1 }}
bounds {{ min -0.8 -0.05 -0.8  max 0.8 0.8 0.8 }}
material tinted {{ ior 1  absorption {} {} {} }}
material white {{ albedo 1 1 1  schlick 1 }}
object slab {{ material tinted  intersect {{ plane {{ point 0 0.5 0  normal 0 1 0 }}  plane {{ point 0 {} 0  normal 0 -1 0 }} }} }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                                         sigma.x, sigma.y, sigma.z, 0.5 - thickness);
    const ImageRGBA img = render(text);
    const float* centre = img.at(img.width / 2, img.height / 2);
    for (int c = 0; c < 3; ++c) {
        // Down through the slab to the floor, and back up through it to the camera.
        const double expected = std::exp(-2.0 * sigma[c] * thickness) / kPi;
        EXPECT_NEAR(centre[c], expected, 0.02 * expected) << "channel " << c;
    }
}

// Every sample renders at a small size, finite, with the validation layer silent, and shows
// something other than a flat colour.
namespace {
class Sample : public SweepPhysics, public ::testing::WithParamInterface<std::string> {};
}  // namespace

TEST_P(Sample, SamplesRender) {
    const std::filesystem::path path = GetParam();
    Scene scene = loadScene(path.string());
    scene.render.width = 64;
    scene.render.height = 48;
    scene.render.slices = 24;
    const ImageRGBA img = render(scene);
    double lo = 1e30, hi = -1e30;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            lo = std::min(lo, luminance(img.at(x, y)));
            hi = std::max(hi, luminance(img.at(x, y)));
        }
    EXPECT_GT(hi - lo, 0.05) << path;
}

namespace {
const std::vector<std::string> kSamples = test::sceneFiles(std::string(CAUSTICA_SOURCE_DIR) + "/samples");
}  // namespace

INSTANTIATE_TEST_SUITE_P(SweepPhysics, Sample, ::testing::ValuesIn(kSamples), test::sceneFileName);

TEST(SweepPhysicsSamples, AtLeastThreeAreRendered) { EXPECT_GE(kSamples.size(), 3u); }

namespace {

// Roots t0 <= t1 of the ray o + t d on the ellipsoid (x - c)/r; false when it misses.
bool ellipsoidHits(glm::dvec3 o, glm::dvec3 d, glm::dvec3 c, glm::dvec3 r, double& t0, double& t1) {
    const glm::dvec3 oc = (o - c) / r, dd = d / r;
    const double a = glm::dot(dd, dd), b = 2.0 * glm::dot(oc, dd), cc = glm::dot(oc, oc) - 1.0;
    const double disc = b * b - 4.0 * a * cc;
    if (disc < 0.0) return false;
    t0 = (-b - std::sqrt(disc)) / (2.0 * a);
    t1 = (-b + std::sqrt(disc)) / (2.0 * a);
    return true;
}

}  // namespace

// View rays that are totally reflected inside glass and turn back toward the camera leave the
// plane sweep; they are finished off the sweep and see what lies there. A glass ellipsoid over a
// white floor (Fig. 4a's, Lambertian): an exact trace finds the pixels whose ray is reflected
// inside, leaves toward the camera and lands on the lit floor; the sweep shows the lit floor
// there (E cos(theta)/pi less the Fresnel losses), not the environment.
TEST_F(SweepPhysics, ViewRaysTurnedBackByGlassSeeTheLitFloor) {
    const Scene scene = parseScene(R"(
render { width 128 height 96 slices 96 }
camera { eye 0 1.6 3.2  target 0 0.35 0  up 0 1 0  fov 40 }
light { direction -0.25 -1 -0.45  irradiance 1 1 1 }
environment { radiance 0.05 0.05 0.05 }
bounds { min -2 -0.05 -2  max 2 1.5 2 }
material glass { ior 1.5 }
material white { albedo 1 1 1  schlick 1 }
object lens { material glass  ellipsoid { center 0 0.5 0  radii 0.6 0.4 0.4 } }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)",
                                   "turned-back.scene");
    const glm::dvec3 c(0, 0.5, 0), r(0.6, 0.4, 0.4);
    const glm::dvec3 light = glm::normalize(glm::dvec3(-0.25, -1, -0.45));
    const glm::dvec3 forward = glm::normalize(scene.camera.target - scene.camera.eye);
    const double n = 1.5, lit = -light.y / kPi;
    auto normalAt = [&](glm::dvec3 p) { return glm::normalize((p - c) / (r * r)); };
    const ImageRGBA img = render(scene);
    double sum = 0.0;
    int count = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const Ray ray = pixelRay(scene, x, y);
            double t0, t1;
            if (!ellipsoidHits(ray.origin, ray.dir, c, r, t0, t1) || t0 <= 0.0) continue;
            glm::dvec3 p = ray.origin + t0 * ray.dir;
            glm::dvec3 d = glm::refract(ray.dir, normalAt(p), 1.0 / n);
            bool reflected = false, out = false;
            for (int k = 0; k < 8 && !out; ++k) {
                if (!ellipsoidHits(p, d, c, r, t0, t1)) break;
                p += t1 * d;
                const glm::dvec3 inward = -normalAt(p);
                const glm::dvec3 e = glm::refract(d, inward, n);
                if (glm::dot(e, e) == 0.0) {
                    d = glm::reflect(d, inward);
                    reflected = true;
                } else {
                    d = glm::normalize(e);
                    out = true;
                }
            }
            if (!out || !reflected || glm::dot(d, forward) > -0.05 || d.y >= 0.0) continue;
            const glm::dvec3 floor = p + (-p.y / d.y) * d;
            if (std::abs(floor.x) > 1.9 || std::abs(floor.z) > 1.9) continue;
            if (ellipsoidHits(floor, -light, c, r, t0, t1) && t1 > 0.0) continue;  // in the lens's shadow
            sum += luminance(img.at(x, y));
            ++count;
        }
    ASSERT_GE(count, 5) << "no pixel of this kind";
    const double mean = sum / count;
    std::printf("[physics] %d pixels turned back onto the lit floor: mean radiance %.3f (floor E cos/pi = %.3f)\n", count,
                mean, lit);
    EXPECT_GT(mean, 0.5 * lit);
    EXPECT_LT(mean, 1.1 * (lit + 0.05));
}
