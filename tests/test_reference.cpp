// The reference renderer against analytic answers, at tiny sizes: a lit Lambertian floor, the
// same floor by light tracing alone (the pixel weights of the splats), the focal spot of a ball
// lens, the transmission of an absorbing glass slab, energy bounds, determinism, finiteness.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include <fmt/format.h>
#include <glm/glm.hpp>

#include <caustica/dsl/parser.hpp>
#include <caustica/reference.hpp>

#include "optics_test.hpp"
#include "param_test.hpp"
#include "render_test.hpp"

using namespace caustica;
using caustica::test::cookTorrance;
using caustica::test::fresnel;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A pinhole camera as the renderer builds it (pack.cpp), for projecting points in the tests.
struct TestCamera {
    glm::dvec3 eye, right, up, forward;
    double tanHalf, aspect;
    int width, height;

    explicit TestCamera(const Scene& s) {
        eye = s.camera.eye;
        forward = glm::normalize(s.camera.target - s.camera.eye);
        right = glm::normalize(glm::cross(forward, s.camera.up));
        up = glm::cross(right, forward);
        tanHalf = std::tan(glm::radians(s.camera.fov) * 0.5);
        width = s.render.width;
        height = s.render.height;
        aspect = double(width) / double(height);
    }
    // Direction through image point (x, y) in pixels (0..width, 0..height, y down).
    glm::dvec3 direction(double x, double y) const {
        const double nx = x / width * 2.0 - 1.0, ny = y / height * 2.0 - 1.0;
        return glm::normalize(forward + nx * tanHalf * aspect * right - ny * tanHalf * up);
    }
    glm::dvec2 project(const glm::dvec3& p) const {
        const glm::dvec3 w = p - eye;
        const double cz = glm::dot(w, forward);
        const double nx = glm::dot(w, right) / (cz * tanHalf * aspect), ny = -glm::dot(w, up) / (cz * tanHalf);
        return {(nx * 0.5 + 0.5) * width, (ny * 0.5 + 0.5) * height};
    }
    // Where the ray through (x, y) meets the plane y = 0, if it does in front of the eye.
    bool floorPoint(double x, double y, glm::dvec3& out) const {
        const glm::dvec3 d = direction(x, y);
        if (d.y >= -1e-9) return false;
        out = eye + d * (-eye.y / d.y);
        return true;
    }
    // Area of the pixel's footprint on the floor y = 0 (0 when a corner misses it).
    double floorFootprint(int px, int py) const {
        glm::dvec3 c[4];
        const double xs[4] = {0, 1, 1, 0}, ys[4] = {0, 0, 1, 1};
        for (int i = 0; i < 4; ++i)
            if (!floorPoint(px + xs[i], py + ys[i], c[i])) return 0.0;
        double area = 0.0;
        for (int i = 0; i < 4; ++i) area += c[i].x * c[(i + 1) % 4].z - c[(i + 1) % 4].x * c[i].z;
        return 0.5 * std::abs(area);
    }
};

double luminance(const float* p) { return (double(p[0]) + double(p[1]) + double(p[2])) / 3.0; }

bool allFinite(const ImageRGBA& image) {
    for (float v : image.pixels)
        if (!std::isfinite(v)) return false;
    return true;
}

// One reference renderer for the suite (test::RenderTest).
class ReferenceTest : public test::RenderTest {
protected:
    ImageRGBA render(const Scene& scene, ReferenceOptions options) {
        ReferenceRenderer& reference = referenceRenderer();
        ImageRGBA image = reference.render(scene, options);
        stats_ = reference.lastStats();
        return image;
    }
    ReferenceStats stats_;
};

// A white Lambertian floor (albedo 0.8) under a light of irradiance 2 at 30 degrees from the
// normal, black surroundings: every pixel sees L = rho E cos(theta) / pi.
const char* kFloorScene = R"(
render      { width 48 height 32 }
camera      { eye 0 1.5 1.0  target 0 0 0  up 0 1 0  fov 30 }
light       { direction 0 -0.8660254 -0.5  irradiance 2 2 2 }
environment { radiance 0 0 0 }
bounds      { min -2 -0.1 -2  max 2 1.6 2 }
material white { albedo 0.8 0.8 0.8  schlick 1 }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)";

TEST_F(ReferenceTest, LitLambertianFloorIsRhoECosOverPi) {
    Scene scene = parseScene(kFloorScene, "floor.scene");
    ReferenceOptions options;
    options.spp = 2;
    const ImageRGBA image = render(scene, options);
    ASSERT_TRUE(allFinite(image));
    const double expected = 0.8 * 2.0 * 0.8660254 / kPi;
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x)
            for (int c = 0; c < 3; ++c)
                ASSERT_NEAR(image.at(x, y)[c], expected, 1e-3 * expected) << "pixel " << x << "," << y;
    EXPECT_EQ(stats_.passes, 2);
}

// The same floor by light tracing alone: the splats' pixel weights P f cos(theta_x) /
// (r^2 cos^3(theta) A_pixel) must give the same radiance in every part of the image.
TEST_F(ReferenceTest, LightTracedFloorMatchesAnalyticRadiance) {
    Scene scene = parseScene(kFloorScene, "floor.scene");
    ReferenceOptions options;
    options.spp = 6;
    options.lightPathsPerPixel = 16;
    options.lightTraceDirect = true;
    const ImageRGBA image = render(scene, options);
    ASSERT_TRUE(allFinite(image));
    const double expected = 0.8 * 2.0 * 0.8660254 / kPi;
    // Bands of rows (distance and cos(theta) change down the image) and of columns.
    for (int band = 0; band < 4; ++band) {
        double rows = 0.0, cols = 0.0;
        int nr = 0, nc = 0;
        for (int y = 0; y < image.height; ++y)
            for (int x = 0; x < image.width; ++x) {
                if (y * 4 / image.height == band) rows += luminance(image.at(x, y)), nr++;
                if (x * 4 / image.width == band) cols += luminance(image.at(x, y)), nc++;
            }
        EXPECT_NEAR(rows / nr, expected, 0.04 * expected) << "row band " << band;
        EXPECT_NEAR(cols / nc, expected, 0.04 * expected) << "column band " << band;
    }
}

// A glass ball (n = 1.5, R = 0.25) lit from straight above focuses paraxial light at
// f = n R / (2 (n - 1)) = 0.375 from its centre: with the floor there, the brightest pixel is
// the projection of the point below the centre, far brighter than the directly lit floor.
const char* kBallLensScene = R"(
render      { width 64 height 48 }
camera      { eye 0.02 0.35 1.2  target 0.02 0 0  up 0 1 0  fov 30 }
light       { direction 0 -1 0  irradiance 1 1 1 }
environment { radiance 0 0 0 }
bounds      { min -1 -0.05 -1  max 1 0.8 1 }
material glass { ior 1.5  absorption 0 0 0  roughness 0.02 }
material white { albedo 0.5 0.5 0.5  schlick 1 }
object ball  { material glass  sphere { center 0.05 0.375 -0.03  radius 0.25 } }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)";

TEST_F(ReferenceTest, BallLensFocusesAtNROver2NMinus1) {
    Scene scene = parseScene(kBallLensScene, "ball.scene");
    ReferenceOptions options;
    options.spp = 4;
    options.lightPathsPerPixel = 16;
    const ImageRGBA image = render(scene, options);
    ASSERT_TRUE(allFinite(image));
    const TestCamera camera(scene);
    const double n = 1.5, radius = 0.25;
    const glm::dvec3 centre(0.05, 0.375, -0.03);
    const double focal = n * radius / (2.0 * (n - 1.0));
    const glm::dvec2 predicted = camera.project(centre - glm::dvec3(0.0, focal, 0.0));
    int bx = 0, by = 0;
    double best = -1.0;
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x)
            if (luminance(image.at(x, y)) > best) best = luminance(image.at(x, y)), bx = x, by = y;
    EXPECT_NEAR(bx + 0.5, predicted.x, 2.0) << "brightest pixel " << bx << "," << by;
    EXPECT_NEAR(by + 0.5, predicted.y, 2.0) << "brightest pixel " << bx << "," << by;
    const double direct = 0.5 * 1.0 / kPi;
    EXPECT_GT(best, 10.0 * direct);
}

// Energy: every pixel's share of the floor's irradiance, times its footprint, is bounded by the
// flux that can reach it (direct light on the footprint plus all the light the ball intercepts),
// and the flux on the visible floor, which holds the whole shadow of the ball, is at most what
// falls on it unobstructed.
TEST_F(ReferenceTest, NoReceiverPixelIsBrighterThanEnergyAllows) {
    Scene scene = parseScene(kBallLensScene, "ball.scene");
    ReferenceOptions options;
    options.spp = 4;
    options.lightPathsPerPixel = 16;
    const ImageRGBA image = render(scene, options);
    ASSERT_TRUE(allFinite(image));
    const TestCamera camera(scene);
    const double rho = 0.5, e = 1.0, radius = 0.25;
    const glm::dvec3 centre(0.05, 0.375, -0.03);
    double flux = 0.0, area = 0.0;
    int floorPixels = 0;
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            const double footprint = camera.floorFootprint(x, y);
            glm::dvec3 p;
            if (footprint <= 0.0 || !camera.floorPoint(x + 0.5, y + 0.5, p)) continue;
            if (std::abs(p.x) > 0.95 || std::abs(p.z) > 0.95) continue;
            // Skip pixels whose view of the floor passes through the ball.
            const glm::dvec3 d = glm::normalize(p - camera.eye);
            const glm::dvec3 oc = camera.eye - centre;
            const double b = glm::dot(oc, d), c = glm::dot(oc, oc) - radius * radius;
            if (b * b - c > -1e-3) continue;
            const double irradiance = luminance(image.at(x, y)) * kPi / rho;
            EXPECT_LE(irradiance * footprint, e * footprint + e * kPi * radius * radius)
                << "pixel " << x << "," << y;
            flux += irradiance * footprint;
            area += footprint;
            floorPixels++;
        }
    ASSERT_GT(floorPixels, 500);
    EXPECT_LE(flux, 1.03 * e * area);
    EXPECT_GE(flux, e * area - e * kPi * radius * radius);
}

// A glass slab (n = 1.5, 0.1 m thick, absorption 5 per metre) held over a dark floor, light
// straight down: beneath it the floor receives E T with T = (1-R)^2 e^{-sd} / (1 - R^2 e^{-2sd}),
// R = ((n-1)/(n+1))^2 at normal incidence (about 0.559 here; 0.607 without the Fresnel factors).
// A square glass slab (faces at heights 0.6 and 0.7, half-width `half`) over a dark Lambertian
// floor, lit straight down, seen from `view` (the render and camera blocks).
std::string slabOverDarkFloor(const std::string& view, double half, double absorption, double roughness) {
    return fmt::format(R"({}
light       {{ direction 0 -1 0  irradiance 1 1 1 }}
environment {{ radiance 0 0 0 }}
bounds      {{ min -1 -0.05 -1  max 1 1 1 }}
material glass {{ ior 1.5  absorption {a} {a} {a}  roughness {r} }}
material dark  {{ albedo 0.1 0.1 0.1  schlick 1 }}
object slab {{
  material glass
  intersect {{
    plane {{ point 0 0.7 0  normal 0 1 0 }}
    plane {{ point 0 0.6 0  normal 0 -1 0 }}
    plane {{ point {h} 0 0  normal 1 0 0 }}
    plane {{ point -{h} 0 0  normal -1 0 0 }}
    plane {{ point 0 0 {h}  normal 0 0 1 }}
    plane {{ point 0 0 -{h}  normal 0 0 -1 }}
  }}
}}
object floor {{ material dark  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                       view, fmt::arg("a", absorption), fmt::arg("r", roughness), fmt::arg("h", half));
}

const std::string kSlabScene = slabOverDarkFloor(
    "render { width 48 height 32 }\ncamera { eye 0 0.3 1.1  target 0 0 0  up 0 1 0  fov 40 }", 0.5, 5.0, 0.02);

TEST_F(ReferenceTest, AbsorbingSlabTransmitsFresnelAndBeerLambert) {
    Scene scene = parseScene(kSlabScene, "slab.scene");
    ReferenceOptions options;
    options.spp = 4;
    options.lightPathsPerPixel = 16;
    const ImageRGBA image = render(scene, options);
    ASSERT_TRUE(allFinite(image));
    const TestCamera camera(scene);
    const double n = 1.5, sigma = 5.0, thickness = 0.1, rho = 0.1;
    const double r = ((n - 1) / (n + 1)) * ((n - 1) / (n + 1));
    const double a = std::exp(-sigma * thickness);
    const double transmitted = (1 - r) * (1 - r) * a / (1 - r * r * a * a);
    double shadow = 0.0, lit = 0.0;
    int ns = 0, nl = 0;
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            glm::dvec3 p;
            if (!camera.floorPoint(x + 0.5, y + 0.5, p)) continue;
            const double m = std::max(std::abs(p.x), std::abs(p.z));
            if (m < 0.4) shadow += luminance(image.at(x, y)), ns++;
            if (m > 0.6 && m < 0.95) lit += luminance(image.at(x, y)), nl++;
        }
    ASSERT_GT(ns, 100);
    ASSERT_GT(nl, 20);
    const double direct = rho / kPi;
    EXPECT_NEAR(lit / nl, direct, 0.01 * direct);
    EXPECT_NEAR(shadow / ns / direct, transmitted, 0.03 * transmitted);
}

// The coverage marks the pixels that see the floor through the ball: they lack the caustics seen
// through glass. The directly seen floor is covered everywhere.
TEST_F(ReferenceTest, CoverageMarksPixelsSeenThroughGlass) {
    Scene scene = parseScene(kBallLensScene, "ball.scene");
    scene.render.width = 32;
    scene.render.height = 24;
    scene.camera.eye = glm::dvec3(0.05, 1.2, 0.25);  // above the ball: its middle is seen through it
    scene.camera.target = glm::dvec3(0.05, 0.0, -0.03);
    ReferenceOptions options;
    options.spp = 16;
    options.lightPass = false;
    ReferenceRenderer& reference = referenceRenderer();
    reference.render(scene, options);
    const ImageRGBA& coverage = reference.lastCoverage();
    ASSERT_EQ(coverage.width, 32);
    const TestCamera camera(scene);
    const glm::dvec2 centre = camera.project({0.05, 0.375, -0.03});
    // Only the samples reflected off the ball (Fresnel, a few percent) reach no receiver.
    EXPECT_LT(coverage.at(int(centre.x), int(centre.y))[0], 0.3f);
    EXPECT_GT(coverage.at(0, coverage.height - 1)[0], 0.99f);
    EXPECT_GT(coverage.at(coverage.width - 1, 0)[0], 0.99f);
}

// A ball seen against the sky: its pixels reach no receiver, but inside the glass the reference
// leaves out the lights' highlight on the inner faces (light that came in through glass), so they
// are not covered either. The sky around it is.
TEST_F(ReferenceTest, CoverageMarksInnerFacesLitThroughGlass) {
    Scene scene = parseScene(kBallLensScene, "ball.scene");
    scene.render.width = 32;
    scene.render.height = 24;
    scene.objects.pop_back();  // no floor: every ray ends in the environment
    scene.camera.eye = glm::dvec3(0.05, 1.0, 1.3);
    scene.camera.target = glm::dvec3(0.05, 0.375, -0.03);
    const TestCamera camera(scene);
    const glm::dvec2 centre = camera.project({0.05, 0.375, -0.03});
    ReferenceOptions options;
    options.spp = 8;
    options.lightPass = false;
    ReferenceRenderer& reference = referenceRenderer();
    reference.render(scene, options);
    EXPECT_LT(reference.lastCoverage().at(int(centre.x), int(centre.y))[0], 0.2f);
    EXPECT_GT(reference.lastCoverage().at(0, 0)[0], 0.99f);
}

// A clear glass plate (n 1.5, 0.1 thick) over a dark Lambertian floor, light straight down, seen
// from above through the plate at about 20 degrees: every pixel sees the floor through glass, so
// the floor's light is light -> glass -> floor -> glass -> eye, which neither camera paths nor
// light tracing can find, and the highlight of the light inside the plate on its lower face is
// light -> glass -> inner face -> glass -> eye. Both come from the photons' density estimate at
// the camera paths' visible points. Expected per pixel centre, the camera ray meeting the top at
// cosine c (inside c'):
//   floor  (1 - F(c)) (1 - F(c')) T rho E / pi,  T = (1 - R)/(1 + R) the plate's transmittance
//          to the light (both faces and the light reflected between them), R = F(1);
//   inner  (1 - F(c)) / n^2 CT(up, v', up; 1.5 -> 1) (1 - R) E   (radiance / n^2 leaves the glass);
//   outer  CT(up, v, up; 1 -> 1.5) E   (the top face's highlight, next-event estimated).
// The light reflected between floor and plate (about 1% at albedo 0.1) is left out.
const std::string kPlateScene = slabOverDarkFloor(
    "render { width 32 height 24 }\ncamera { eye 0 1.4 0.5  target 0 0 0  up 0 1 0  fov 16 }", 0.8, 0.0, 0.05);

struct PlateExpectation {
    double floor = 0.0, inner = 0.0, outer = 0.0;  // image means
};

PlateExpectation plateExpectation(const Scene& scene, double alpha) {
    const TestCamera camera(scene);
    const double n = 1.5, rho = 0.1, r = fresnel(1.0, 1.0, n), transmittance = (1.0 - r) / (1.0 + r);
    const glm::dvec3 up(0, 1, 0);
    PlateExpectation e;
    const int pixels = camera.width * camera.height;
    for (int y = 0; y < camera.height; ++y)
        for (int x = 0; x < camera.width; ++x) {
            const glm::dvec3 v = -camera.direction(x + 0.5, y + 0.5);
            const double c = glm::dot(v, up);
            const glm::dvec3 tangent = glm::normalize(v - c * up);
            const double sinInside = std::sqrt(1.0 - c * c) / n, cInside = std::sqrt(1.0 - sinInside * sinInside);
            const glm::dvec3 vInside = cInside * up + sinInside * tangent;
            const double enter = 1.0 - fresnel(c, 1.0, n), leave = 1.0 - fresnel(cInside, n, 1.0);
            e.floor += enter * leave * transmittance * rho / kPi / pixels;
            e.inner += enter / (n * n) * cookTorrance(up, vInside, up, alpha, n, 1.0) * (1.0 - r) / pixels;
            e.outer += cookTorrance(up, v, up, alpha, 1.0, n) / pixels;
        }
    return e;
}

double imageMean(const ImageRGBA& image) {
    double sum = 0.0;
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) sum += luminance(image.at(x, y));
    return sum / (double(image.width) * image.height);
}

TEST_F(ReferenceTest, PhotonsRenderWhatIsSeenThroughGlass) {
    Scene scene = parseScene(kPlateScene, "plate.scene");
    ReferenceOptions options;
    options.spp = 8;
    options.lightPathsPerPixel = 32;
    ReferenceRenderer& reference = referenceRenderer();
    // A sharp highlight (roughness 0.001): the floor alone.
    scene.materials.front().roughness = 0.001;
    const PlateExpectation sharp = plateExpectation(scene, 0.001);
    const ImageRGBA floorOnly = reference.render(scene, options);
    ASSERT_TRUE(allFinite(floorOnly));
    EXPECT_NEAR(imageMean(floorOnly), sharp.floor, 0.04 * sharp.floor);
    // Rendered, so covered, but for the samples reflected inside the plate (a second inner face).
    EXPECT_GT(imageMean(reference.lastCoverage()), 0.97);
    // Roughness 0.05: the highlights are a third of the picture, the inner one twice the outer.
    scene.materials.front().roughness = 0.05;
    const PlateExpectation rough = plateExpectation(scene, 0.05);
    const ImageRGBA image = reference.render(scene, options);
    const double expected = rough.floor + rough.inner + rough.outer;
    std::printf("[reference] plate: floor %.5f (expected %.5f); with highlights %.5f (expected floor %.5f inner %.5f "
                "outer %.5f)\n",
                imageMean(floorOnly), sharp.floor, imageMean(image), rough.floor, rough.inner, rough.outer);
    ASSERT_GT(rough.inner, 0.25 * expected);
    EXPECT_NEAR(imageMean(image), expected, 0.04 * expected);
    // Without density estimation only the outer highlight is left, and the pixels are marked.
    options.photonRadius = 0.0;
    options.lightPathsPerPixel = 1;
    const ImageRGBA without = reference.render(scene, options);
    EXPECT_NEAR(imageMean(without), rough.outer, 0.1 * rough.outer + 0.05 * rough.floor);
    EXPECT_LT(imageMean(reference.lastCoverage()), 0.1);
}

TEST_F(ReferenceTest, FixedSeedIsDeterministicAndSeedsDiffer) {
    Scene scene = parseScene(kBallLensScene, "ball.scene");
    scene.render.width = 32;
    scene.render.height = 24;
    ReferenceOptions options;
    options.spp = 2;
    options.lightPathsPerPixel = 4;
    options.seed = 7;
    const ImageRGBA a = render(scene, options);
    options.submissionTargetMs = 1.0;  // other submission sizes: the same image
    const ImageRGBA b = render(scene, options);
    options.seed = 8;
    const ImageRGBA c = render(scene, options);
    ASSERT_EQ(a.pixels.size(), b.pixels.size());
    EXPECT_EQ(0, std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)));
    EXPECT_NE(0, std::memcmp(a.pixels.data(), c.pixels.data(), a.pixels.size() * sizeof(float)));
}

// The paper's scenes (glossy floors, perturbed glass, a liquid in a vessel) at a tiny size:
// finite, non-negative everywhere.
class SampleScene : public ReferenceTest, public ::testing::WithParamInterface<const char*> {};

TEST_P(SampleScene, SampleScenesAreFiniteAndNonNegative) {
    const char* name = GetParam();
    Scene scene = loadScene(std::string(CAUSTICA_SOURCE_DIR) + "/samples/" + name + ".scene");
    ReferenceOptions options;
    options.width = 32;
    options.height = 24;
    options.spp = 1;
    options.lightPathsPerPixel = 2;
    const ImageRGBA image = render(scene, options);
    ASSERT_TRUE(allFinite(image)) << name;
    double sum = 0.0;
    for (int i = 0; i < image.width * image.height; ++i) {
        for (int c = 0; c < 3; ++c) ASSERT_GE(image.pixels[i * 4 + c], 0.0f) << name;
        sum += luminance(&image.pixels[i * 4]);
    }
    EXPECT_GT(sum, 0.0) << name;
}

INSTANTIATE_TEST_SUITE_P(ReferenceTest, SampleScene, ::testing::Values("fig4-ellipsoid", "fig5-perturbed", "fig6-vessel"),
                         [](const ::testing::TestParamInfo<const char*>& info) { return test::caseName(info.param); });

TEST_F(ReferenceTest, CancelStopsAfterTheSubmissionInFlight) {
    Scene scene = parseScene(kFloorScene, "floor.scene");
    std::atomic<bool> cancel{false};
    ReferenceOptions options;
    options.spp = 1000;
    options.cancel = &cancel;
    int calls = 0;
    options.progress = [&](const ReferenceProgress& p) {
        if (++calls == 3) cancel = true;
        EXPECT_EQ(p.targetPasses, 1000);
    };
    const ImageRGBA image = render(scene, options);
    EXPECT_TRUE(stats_.cancelled);
    EXPECT_EQ(stats_.submissions, 3u);
    ASSERT_TRUE(allFinite(image));
}

}  // namespace
