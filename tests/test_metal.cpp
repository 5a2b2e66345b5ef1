// Metal mirrors (`metal R G B`): the law of reflection and Schlick's reflectance for the light
// they send on and for the view rays that see them, the nephroid caustic of a metal ring, the
// reference against the sweep, and the scene language's checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include <caustica/dsl/parser.hpp>
#include <caustica/features.hpp>
#include <caustica/reference.hpp>
#include <caustica/renderer.hpp>

#include <caustica_shading.h>
#include "sweep_test.hpp"
#include "render_test.hpp"

using namespace caustica;
using caustica::test::kPi;
using caustica::test::pixelRay;
using caustica::test::Ray;

namespace {

class Metal : public test::RenderTest {
protected:
    ImageRGBA render(const Scene& scene) {
        RenderResult r = renderer().render(scene);
        for (float v : r.image.pixels) EXPECT_TRUE(std::isfinite(v) && v >= 0.0f) << "bad pixel " << v;
        return r.image;
    }
};

// Where pixel (x, y)'s ray meets the floor y = 0 (false where it does not, going up).
bool floorPoint(const Scene& scene, int x, int y, glm::dvec3& p) {
    const Ray ray = pixelRay(scene, x, y);
    if (ray.dir.y >= 0.0) return false;
    p = ray.origin + ray.dir * (-ray.origin.y / ray.dir.y);
    return true;
}

// A vertical mirror, the slab -0.45 < x < -0.4 from the floor up to 0.5, its face towards +x lit
// by light travelling down and towards -x at (-0.6, -0.8, 0): the light it reflects, at
// (0.6, -0.8, 0), lands on the floor at x = -0.4 + 0.75 y from height y, so over
// -0.4 < x < -0.025 the floor receives the direct light and the reflected light together.
std::string mirrorScene(const std::string& mirror, int slices) {
    return fmt::format(R"(
render {{ width 96 height 72 slices {} }}
camera {{ eye 0 3 0  target 0 0 0  up 0 0 -1  fov 32 }}
light {{ direction -0.6 -0.8 0  irradiance 2 2 2 }}
environment {{ radiance 0 0 0 }}
bounds {{ min -1 -0.05 -0.8  max 1 0.6 0.8 }}
material white {{ albedo 0.8 0.8 0.8  schlick 1 }}
material mirror {{ {} }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
object mirror {{
  material mirror
  intersect {{
    plane {{ point -0.4 0 0  normal 1 0 0 }}
    plane {{ point -0.45 0 0  normal -1 0 0 }}
    plane {{ point 0 0.5 0  normal 0 1 0 }}
    plane {{ point 0 0 0.6  normal 0 0 1 }}
    plane {{ point 0 0 -0.6  normal 0 0 -1 }}
  }}
}}
)",
                       slices, mirror);
}

// Mean floor radiance (green) over the pixels whose floor point lies in x0 < x < x1, |z| < zMax.
double meanFloor(const Scene& scene, const ImageRGBA& img, double x0, double x1, double zMax, int& count) {
    double sum = 0.0;
    count = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            glm::dvec3 p;
            if (!floorPoint(scene, x, y, p) || p.x <= x0 || p.x >= x1 || std::abs(p.z) >= zMax) continue;
            sum += img.at(x, y)[1];
            ++count;
        }
    return count ? sum / count : 0.0;
}

}  // namespace

// Schlick's metal reflectance: f0 head on, 1 at grazing incidence, in between monotonic.
TEST(MetalShading, SchlickReflectanceRunsFromF0ToOne) {
    const glm::dvec3 f0(0.95, 0.64, 0.54);
    EXPECT_EQ(shading::metalReflectance(f0, 1.0), f0);
    EXPECT_EQ(shading::metalReflectance(f0, 0.0), glm::dvec3(1.0));
    glm::dvec3 last = f0;
    for (double c = 0.95; c >= 0.0; c -= 0.05) {
        const glm::dvec3 r = shading::metalReflectance(f0, c);
        EXPECT_GE(r.y, last.y) << c;
        last = r;
    }
}

// A flat mirror sends the light's irradiance times its reflectance onto the floor where the law
// of reflection says: there the floor is (1 + F) times as bright as beside it, and no brighter
// beyond the reach of the reflected light.
TEST_F(Metal, FlatMirrorReflectsTheLightWhereTheLawOfReflectionSays) {
    const Scene scene = parseScene(mirrorScene("metal 0.8 0.8 0.8", 48), "mirror.scene");
    const ImageRGBA img = render(scene);
    const double f = shading::metalReflectance(glm::dvec3(0.8), 0.6).y;  // cos = |d.x| = 0.6
    const double open = 0.8 * 2.0 * 0.8 / kPi;                         // albedo E cos / pi
    int n = 0;
    const double beside = meanFloor(scene, img, 0.1, 0.8, 0.5, n);
    ASSERT_GT(n, 200);
    EXPECT_NEAR(beside, open, 0.02 * open);
    const double reflected = meanFloor(scene, img, -0.34, -0.09, 0.45, n);
    ASSERT_GT(n, 100);
    EXPECT_NEAR(reflected, (1.0 + f) * open, 0.03 * (1.0 + f) * open);
    // The reflected light's far edge, along the middle row: where the floor falls to half way
    // between the two levels, at x = -0.4 + 0.75 * 0.5 = -0.025 (within two pixels' footprint).
    double edge = 1e9;
    const int y = img.height / 2;
    const double half = (1.0 + 0.5 * f) * open;
    for (int x = 0; x + 1 < img.width; ++x) {
        glm::dvec3 p, q;
        if (!floorPoint(scene, x, y, p) || !floorPoint(scene, x + 1, y, q)) continue;
        if (p.x < -0.3 || p.x > 0.3) continue;
        const double a = img.at(x, y)[1], b = img.at(x + 1, y)[1];
        if ((a - half) * (b - half) <= 0.0 && a != b) {
            edge = p.x + (q.x - p.x) * (a - half) / (a - b);
            break;
        }
    }
    const double pixel = 2.0 * 3.0 * std::tan(glm::radians(16.0)) / img.height;  // one pixel on the floor
    EXPECT_NEAR(edge, -0.025, 2.0 * pixel + 0.01);
    // Behind the mirror (the light's side away from it) its shadow: x < -0.45 up to -0.825.
    const double shadow = meanFloor(scene, img, -0.75, -0.5, 0.45, n);
    ASSERT_GT(n, 50);
    EXPECT_LT(shadow, 0.02 * open);
}

// Without the metal the same slab is a white receiver: the floor beside it gets nothing of it
// (the test above would fail without the reflection).
TEST_F(Metal, AWhiteSlabInTheMirrorsPlaceReflectsNothingOntoTheFloor) {
    const Scene scene = parseScene(mirrorScene("albedo 0.8 0.8 0.8", 48), "slab.scene");
    const ImageRGBA img = render(scene);
    const double open = 0.8 * 2.0 * 0.8 / kPi;
    int n = 0;
    const double near = meanFloor(scene, img, -0.34, -0.09, 0.45, n);
    ASSERT_GT(n, 100);
    EXPECT_NEAR(near, open, 0.03 * open);
}

// A metal floor seen against a constant environment returns F(cos) of it in every pixel (the
// light, reflected up, is seen by none of them), whether
// the reflected ray keeps going with the sweep (a camera looking across the floor) or turns back
// against it (a camera looking down on it: finished off the sweep).
TEST_F(Metal, MetalFloorReflectsTheEnvironmentBySchlick) {
    for (const char* camera : {"eye 0 0.8 3  target 0 0 0", "eye 0 3 0.4  target 0 0 0"}) {
        const Scene scene = parseScene(fmt::format(R"(
render {{ width 64 height 48 slices 16 }}
camera {{ {}  up 0 1 0  fov 30 }}
light {{ direction 0.3 -1 -0.2  irradiance 2 2 2 }}
environment {{ radiance 0.5 0.5 0.5 }}
bounds {{ min -3 -0.1 -3  max 3 0.5 3 }}
material copper {{ metal 0.95 0.64 0.54 }}
object floor {{ material copper  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                                                   camera),
                                       "metal-floor.scene");
        const ImageRGBA img = render(scene);
        int checked = 0;
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x) {
                const Ray ray = pixelRay(scene, x, y);
                if (ray.dir.y >= 0.0) continue;
                const glm::dvec3 p = ray.origin + ray.dir * (-ray.origin.y / ray.dir.y);
                if (std::abs(p.x) > 2.5 || std::abs(p.z) > 2.5) continue;
                const glm::dvec3 expected = 0.5 * shading::metalReflectance(glm::dvec3(0.95, 0.64, 0.54), -ray.dir.y);
                for (int c = 0; c < 3; ++c)
                    EXPECT_NEAR(img.at(x, y)[c], expected[c], 0.01 * expected[c]) << camera << " at " << x << "," << y;
                ++checked;
            }
        EXPECT_GT(checked, 300) << camera;
    }
}

// Parallel light reflected inside a metal ring standing on a floor draws the nephroid: its cusp
// lies on the floor at half the ring's radius from the axis, towards where the light travels
// (the paraxial focus of the concave wall, R / 2). The floor is brightest just inside the cusp
// (towards the wall), nearer to it the finer the sampling: counting rays in 3 mm bins along the
// axis puts the brightest bin at 0.21 R / 0.4. The camera looks down on the cusp from above, at
// 4.4 mm a pixel; the light grid has about 3.6 mm texels.
TEST_F(Metal, RingDrawsTheNephroidCuspAtHalfTheRadius) {
    const double radius = 0.4;
    const Scene scene = parseScene(R"(
render { width 128 height 96 slices 48  light_scale 3 }
camera { eye -0.2 3 0  target -0.2 0 0  up 0 0 -1  fov 8 }
light { direction -0.7071 -0.7071 0  irradiance 1 1 1 }
environment { radiance 0 0 0 }
bounds { min -0.5 -0.05 -0.5  max 0.5 0.32 0.5 }
material white { albedo 0.8 0.8 0.8  schlick 1 }
material steel { metal 0.9 0.9 0.9 }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
object ring {
  material steel
  subtract {
    intersect {
      cylinder { center 0 0 0  axis 0 1 0  radius 0.43 }
      plane { point 0 0.3 0  normal 0 1 0 }
    }
    cylinder { center 0 0 0  axis 0 1 0  radius 0.4 }
  }
}
)",
                                   "ring.scene");
    const RenderResult r = renderer().render(scene);
    const ImageRGBA& img = r.image;
    // The brightest pixel of floor inside the ring, away from its wall.
    double best = -1.0;
    glm::dvec3 cusp(0.0);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            glm::dvec3 p;
            if (!floorPoint(scene, x, y, p) || glm::length(glm::dvec2(p.x, p.z)) > 0.8 * radius) continue;
            if (img.at(x, y)[1] > best) {
                best = img.at(x, y)[1];
                cusp = p;
            }
        }
    // The direct light on the floor in the opening is 0.8 cos45 / pi; the cusp is far brighter.
    EXPECT_GT(best, 10.0 * 0.8 * 0.7071 / kPi);
    // At most three light texels inside the cusp, and not outside it by more than one.
    EXPECT_LE(cusp.x, -0.5 * radius + 0.004) << "brightest at " << cusp.x << ", " << cusp.z;
    EXPECT_GE(cusp.x, -0.5 * radius - 0.011) << "brightest at " << cusp.x << ", " << cusp.z;
    EXPECT_NEAR(cusp.z, 0.0, 0.006);
}

// The reference follows the light off the mirror too: its floor in the reflected light is (1 + F)
// times the open floor, as the sweep's, within its noise.
TEST_F(Metal, ReferenceAgreesOnTheFlatMirror) {
    Scene scene = parseScene(mirrorScene("metal 0.8 0.8 0.8", 32), "mirror.scene");
    scene.render.width = 48;
    scene.render.height = 36;
    ReferenceOptions options;
    options.spp = 64;
    const ImageRGBA ref = referenceRenderer().render(scene, options);
    const double f = shading::metalReflectance(glm::dvec3(0.8), 0.6).y;
    int n = 0;
    const double beside = meanFloor(scene, ref, 0.1, 0.8, 0.5, n);
    ASSERT_GT(n, 50);
    const double reflected = meanFloor(scene, ref, -0.34, -0.09, 0.45, n);
    ASSERT_GT(n, 20);
    EXPECT_NEAR(reflected / beside, 1.0 + f, 0.06 * (1.0 + f));
}

// The scene language: metals are opaque mirrors, and what they do not use is a located error.
TEST(MetalLanguage, MetalParsesAndItsConflictsAreLocatedErrors) {
    const Scene ok = parseScene("light { direction 0 -1 0 irradiance 1 1 1 }\nmaterial m { metal 0.9 0.8 0.7 }\nobject o { material m sphere { center 0 0 0 radius 1 } }\n",
                                "ok.scene");
    ASSERT_EQ(ok.materials.size(), 1u);
    EXPECT_EQ(ok.materials[0].metal, glm::dvec3(0.9, 0.8, 0.7));
    EXPECT_FALSE(ok.materials[0].transparent);
    EXPECT_TRUE(deriveFeatures(ok).hasMetal);
    const struct {
        const char* material;
        const char* message;
    } bad[] = {
        {"material m { ior 1.5  metal 0.9 0.9 0.9 }", "parameter 'metal' is not used by a transparent material"},
        {"material m { metal 0.9 0.9 0.9  albedo 0.5 0.5 0.5 }", "parameter 'albedo' is not used by a metal"},
        {"material m { metal 0.9 0.9 0.9  roughness 0.2 }", "parameter 'roughness' is not used by a metal"},
        {"material m { metal 0 0 0 }", "'metal' reflects nothing at 0 0 0"},
        {"material m { metal 1.2 0.5 0.5 }", "'metal' must be in [0, 1]"},
    };
    for (const auto& b : bad) {
        const std::string text = std::string(b.material) + "\nobject o { material m sphere { center 0 0 0 radius 1 } }\n";
        const LoadResult r = parseSceneText(text, "bad.scene");
        ASSERT_FALSE(r.ok()) << b.material;
        bool found = false;
        for (const Diagnostic& d : r.diagnostics)
            if (d.isError() && d.message.find(b.message) != std::string::npos) {
                found = true;
                EXPECT_EQ(d.loc.line, 1) << b.material;
                EXPECT_GT(d.loc.column, 1) << b.material;
            }
        EXPECT_TRUE(found) << b.material;
    }
}
