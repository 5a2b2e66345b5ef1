// Triangle meshes in the sweep and in the reference: a mesh floor in the place of the analytic
// one, shadows cast by meshes under every light transport, a texture seen in the light, in the
// shadow and through glass where the exact trace says, a mesh hiding a functional object, and
// vertex normals interpolated or flat. The models are made in code (tests/mesh_test.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <vector>

#include <fmt/format.h>

#include <caustica/dsl/parser.hpp>
#include <caustica/image.hpp>
#include <caustica/reference.hpp>
#include <caustica/renderer.hpp>

#include "mesh_test.hpp"
#include "param_test.hpp"
#include "render_test.hpp"
#include "sweep_test.hpp"

using namespace caustica;
using caustica::test::luminance;
using caustica::test::pixelRay;
using caustica::test::Ray;

namespace {

class MeshRender : public test::RenderTest {
protected:
    ImageRGBA render(const Scene& scene) {
        RenderResult r = renderer().render(scene);
        for (float v : r.image.pixels) EXPECT_TRUE(std::isfinite(v)) << "non-finite pixel";
        return r.image;
    }
};

int materialIndex(const Scene& s, const std::string& name) {
    for (std::size_t i = 0; i < s.materials.size(); ++i)
        if (s.materials[i].name == name) return int(i);
    ADD_FAILURE() << "no material " << name;
    return -1;
}

// The scene without its object `name`.
Scene without(Scene s, const std::string& name) {
    std::erase_if(s.objects, [&](const Object& o) { return o.name == name; });
    return s;
}

// A glass ball of index 1.5 (radius 0.25, centre at height 0.5) over a white floor at y = 0, lit
// at 45 degrees, seen from above (as the caustic tests of test_render_physics.cpp).
constexpr double kBallRadius = 0.25;
std::string ballOverFloor(double environment, double ior, double height, int size = 96, int slices = 48) {
    return fmt::format(R"(
render {{ width {0} height {0} slices {1} }}
camera {{ eye 1.2 3 0.001  target 0.5 0 0  up 0 1 0  fov 26 }}
light {{ direction 0.70710678 -0.70710678 0  irradiance 1 1 1 }}
environment {{ radiance {2} {2} {2} }}
bounds {{ min -0.8 -0.05 -0.8  max 1.5 1 0.8 }}
material white {{ albedo 1 1 1  schlick 1 }}
material glass {{ ior {5} }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
object ball {{ material glass  sphere {{ center 0 {3} 0  radius {4} }} }}
)",
                       size, slices, environment, height, kBallRadius, ior);
}

// The mean luminance of the 3x3 box around the brightest pixel.
double peak3x3(const ImageRGBA& img) {
    double best = 0.0;
    for (int y = 1; y + 1 < img.height; ++y)
        for (int x = 1; x + 1 < img.width; ++x) {
            double sum = 0.0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) sum += luminance(img.at(x + dx, y + dy));
            best = std::max(best, sum / 9.0);
        }
    return best;
}

// The luminance summed over the brightest `fraction` of the pixels.
double brightestEnergy(const ImageRGBA& img, double fraction) {
    std::vector<double> l;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) l.push_back(luminance(img.at(x, y)));
    std::sort(l.begin(), l.end(), std::greater<>());
    double sum = 0.0;
    for (std::size_t i = 0; i < std::size_t(double(l.size()) * fraction); ++i) sum += l[i];
    return sum;
}

double meanLuminance(const ImageRGBA& img) {
    double sum = 0.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) sum += luminance(img.at(x, y));
    return sum / (double(img.width) * img.height);
}

double meanAbsDifference(const ImageRGBA& a, const ImageRGBA& b) {
    double sum = 0.0;
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x) sum += std::abs(luminance(a.at(x, y)) - luminance(b.at(x, y)));
    return sum / (double(a.width) * a.height);
}

}  // namespace

// A mesh square where the analytic floor was renders the same picture: the lit floor, the ball's
// shadow and its caustic (the energy of the brightest pixels and the focus's 3x3 peak).
TEST_F(MeshRender, FloorMeshRendersAsTheAnalyticFloor) {
    // The floor near the focus of the ball (f = n R / (2 (n - 1)) along the light).
    const double n = 1.2, height = n * kBallRadius / (2 * (n - 1)) * std::cos(glm::radians(45.0));
    const Scene analytic = parseScene(ballOverFloor(0.0, n, height), "ball.scene");
    Scene meshed = without(analytic, "floor");
    meshed.meshes.push_back(test::meshOf("floor", test::floorModel(3.0), materialIndex(analytic, "white")));
    const ImageRGBA a = render(analytic), m = render(meshed);
    // The hierarchy was built for the first render of the mesh and is kept for the next.
    EXPECT_EQ(renderer().render(meshed).bvhBuildMs, 0.0);
    Scene other = meshed;
    other.meshes[0].model = std::make_shared<const TriangleMesh>(test::floorModel(3.0));
    const RenderResult rebuilt = renderer().render(other);
    EXPECT_GT(rebuilt.bvhBuildMs, 0.0) << "a new model needs its own hierarchy";
    EXPECT_EQ(rebuilt.meshTriangles, 2u);
    const double mean = meanLuminance(a);
    ASSERT_GT(mean, 0.05);
    EXPECT_LT(meanAbsDifference(a, m), 0.03 * mean) << "the mesh floor's picture differs";
    const double ea = brightestEnergy(a, 0.02), em = brightestEnergy(m, 0.02);
    EXPECT_NEAR(em / ea, 1.0, 0.05) << "caustic energy: analytic " << ea << ", mesh " << em;
    const double pa = peak3x3(a), pm = peak3x3(m);
    EXPECT_GT(pa, 2.0 * std::cos(glm::radians(45.0)) / test::kPi) << "no caustic to compare";
    EXPECT_NEAR(pm / pa, 1.0, 0.1) << "caustic peak: analytic " << pa << ", mesh " << pm;
}

// The same through the scene language: the shipped tests/models/quad.glb (8 x 8 m at y = 0, no
// material: glTF's default, a white diffuse receiver) in the place of the floor.
TEST_F(MeshRender, GltfFloorFromTheSceneLanguageRendersAsTheAnalyticFloor) {
    const double n = 1.2, height = n * kBallRadius / (2 * (n - 1)) * std::cos(glm::radians(45.0));
    std::string text = ballOverFloor(0.0, n, height, 64, 32);
    const Scene analytic = parseScene(text, "ball.scene");
    const std::string floor = "object floor { material white  plane { point 0 0 0  normal 0 1 0 } }\n";
    const std::size_t at = text.find(floor);
    ASSERT_NE(at, std::string::npos);
    text.replace(at, floor.size(), "mesh floor { file \"quad.glb\" }\n");
    // Named as a file of tests/models, where its relative path resolves.
    const Scene meshed = parseScene(text, std::string(CAUSTICA_SOURCE_DIR) + "/tests/models/ball.scene");
    ASSERT_EQ(meshed.meshes.size(), 1u);
    const ImageRGBA a = render(analytic), m = render(meshed);
    EXPECT_LT(meanAbsDifference(a, m), 0.03 * meanLuminance(a));
    EXPECT_NEAR(peak3x3(m) / peak3x3(a), 1.0, 0.1);
}

// An opaque mesh square above the floor shadows it along the light, and the floor beside the
// shadow stays lit, under every light transport: deposits, the plane's light looked up, gather.
namespace {
struct Transport {
    const char* name;
    const char* render;  // render keys
    double shadow;       // the most light the shadow keeps, of the lit floor's
};
class MeshShadow : public MeshRender, public ::testing::WithParamInterface<Transport> {};
}  // namespace

TEST_P(MeshShadow, MeshSquareShadowsTheFloor) {
    const std::string text = fmt::format(R"(
render {{ width 64 height 48 slices 24 {} }}
camera {{ eye 0 3 1.2  target 0 0 0  up 0 1 0  fov 40 }}
light {{ direction 0.8 -0.6 0  irradiance 1 1 1 }}
bounds {{ min -1.5 -0.1 -1.5  max 1.5 0.8 1.5 }}
material white {{ albedo 1 1 1  schlick 1 }}
object floor {{ material white  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                                         GetParam().render);
    Scene scene = parseScene(text, "shadow.scene");
    const double height = 0.5, half = 0.3;
    scene.meshes.push_back(test::meshOf("plate", test::floorModel(half, height), materialIndex(scene, "white")));
    const ImageRGBA img = render(scene);
    if (std::getenv("CAUSTICA_TEST_IMAGES")) writeImage(fmt::format("/tmp/mesh-shadow-{}.png", GetParam().name), img);
    const glm::dvec3 light = glm::normalize(glm::dvec3(0.8, -0.6, 0));
    int shadowed = 0, lit = 0;
    double shadowSum = 0.0, litSum = 0.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const Ray ray = pixelRay(scene, x, y);
            // Pixels that see the plate itself are left out.
            const double tp = (height - ray.origin.y) / ray.dir.y;
            const glm::dvec3 onPlate = ray.origin + tp * ray.dir;
            if (std::abs(onPlate.x) < half + 0.05 && std::abs(onPlate.z) < half + 0.05) continue;
            const double t = -ray.origin.y / ray.dir.y;
            const glm::dvec3 p = ray.origin + t * ray.dir;
            if (std::abs(p.x) > 1.4 || std::abs(p.z) > 1.4) continue;
            // Where the light's ray to p crosses the plate's height.
            const glm::dvec3 q = p + light * ((height - p.y) / light.y);
            const double inside = std::max(std::abs(q.x), std::abs(q.z));
            if (inside < half - 0.08) {
                shadowSum += luminance(img.at(x, y));
                ++shadowed;
            } else if (inside > half + 0.15) {
                litSum += luminance(img.at(x, y));
                ++lit;
            }
        }
    ASSERT_GT(shadowed, 20);
    ASSERT_GT(lit, 200);
    const double expected = light.y * -1.0 / test::kPi;  // E cos / pi on the lit floor
    EXPECT_NEAR(litSum / lit, expected, 0.1 * expected) << "the floor beside the shadow";
    EXPECT_LT(shadowSum / shadowed, GetParam().shadow * expected) << "no shadow under the mesh";
}

INSTANTIATE_TEST_SUITE_P(Transports, MeshShadow,
                         // The gather filters the light on every plane: its shadows blur with distance.
                         ::testing::Values(Transport{"Deposits", "", 0.1}, Transport{"LookedUp", "deposits 0", 0.1},
                                           Transport{"Gather", "gather 1", 0.4}),
                         [](const ::testing::TestParamInfo<Transport>& info) { return std::string(info.param.name); });

// A checker texture on a mesh floor (glTF's own material, base colour factor white) shows where
// the floor is lit, in the glass ball's shadow (lit by the surroundings) and through the ball,
// refracted where the exact trace of the view ray says.
TEST_F(MeshRender, TextureShowsInTheLightInTheShadowAndThroughGlass) {
    constexpr double kBallHeight = 0.5;
    const Scene base = parseScene(ballOverFloor(0.3, 1.5, kBallHeight), "ball.scene");
    Scene scene = without(base, "floor");
    constexpr int kCells = 4;
    const double period = 1.0;  // uv = (x, z) / period: a square is 0.25 m
    TriangleMesh model = test::floorModel(3.0, 0.0, period);
    model.textures.push_back(test::checkerTexture(kCells, 4));
    MeshMaterial material;
    material.texture = 0;
    material.metallic = 0.0;
    model.materials = {material};
    scene.meshes.push_back(test::meshOf("floor", std::move(model)));
    const ImageRGBA img = render(scene);
    if (std::getenv("CAUSTICA_TEST_IMAGES")) writeImage("/tmp/mesh-texture.png", img);

    const glm::dvec3 centre(0, kBallHeight, 0), light = glm::normalize(glm::dvec3(1, -1, 0));
    auto sphereHit = [&](glm::dvec3 o, glm::dvec3 d, bool far, double& t) {
        const glm::dvec3 oc = o - centre;
        const double b = glm::dot(oc, d), c = glm::dot(oc, oc) - kBallRadius * kBallRadius, disc = b * b - c;
        if (disc < 0.0) return false;
        t = far ? -b + std::sqrt(disc) : -b - std::sqrt(disc);
        return t > 1e-9;
    };
    enum { kLit, kShadow, kThroughGlass };
    int agree[3] = {0, 0, 0}, total[3] = {0, 0, 0};
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            Ray ray = pixelRay(scene, x, y);
            int kind = kLit;
            double t;
            if (sphereHit(ray.origin, ray.dir, false, t)) {
                const glm::dvec3 p1 = ray.origin + t * ray.dir, n1 = glm::normalize(p1 - centre);
                const glm::dvec3 d1 = glm::refract(ray.dir, n1, 1.0 / 1.5);
                double t2;
                if (!sphereHit(p1, d1, true, t2)) continue;
                const glm::dvec3 p2 = p1 + t2 * d1, n2 = glm::normalize(centre - p2);
                const glm::dvec3 d2 = glm::refract(d1, n2, 1.5);
                if (glm::length(d2) < 0.5 || d2.y >= 0.0) continue;  // total internal reflection, or up
                ray = {p2, d2};
                kind = kThroughGlass;
            }
            const glm::dvec3 q = ray.origin + (-ray.origin.y / ray.dir.y) * ray.dir;
            if (q.x < -0.75 || q.x > 1.45 || std::abs(q.z) > 0.75) continue;
            if (kind == kLit && sphereHit(q, -light, false, t)) kind = kShadow;
            // Away from the squares' borders by more than a pixel's footprint through the glass.
            if (test::checkerBorderDistance(glm::dvec2(q.x, q.z) / period, kCells) < (kind == kThroughGlass ? 0.05 : 0.03))
                continue;
            const bool red = test::checkerRedAt(glm::dvec2(q.x, q.z) / period, kCells);
            const float* px = img.at(x, y);
            if (px[0] <= 0.0f) continue;
            const double greenToRed = px[1] / px[0];
            ++total[kind];
            if (red ? greenToRed < 0.3 : greenToRed > 0.7) ++agree[kind];
        }
    const char* names[3] = {"lit", "in the shadow", "through the glass"};
    for (int k = 0; k < 3; ++k) {
        ASSERT_GT(total[k], 15) << names[k];
        EXPECT_GT(double(agree[k]) / total[k], 0.9) << names[k] << ": " << agree[k] << " of " << total[k]
                                                    << " pixels show the texture's colour";
    }
}

// A mesh wall in front of a functional ball hides the part of it behind the wall; beside the wall
// the ball shows.
TEST_F(MeshRender, MeshInFrontHidesAFunctionalObject) {
    Scene scene = parseScene(R"(
render { width 64 height 48 slices 24 }
camera { eye 0 0.5 3  target 0 0.5 0  up 0 1 0  fov 40 }
light { direction 0 -0.3 -1  irradiance 1 1 1 }
environment { radiance 0.3 0.3 0.3 }
bounds { min -1.5 -0.5 -1.5  max 1.5 1.5 1.5 }
material red { albedo 1 0 0  schlick 1 }
material blue { albedo 0 0 1  schlick 1 }
object ball { material red  sphere { center 0 0.5 0  radius 0.6 } }
)",
                             "wall.scene");
    const double x0 = -1.0, x1 = 0.0, y0 = 0.0, y1 = 1.2, z = 1.0;
    scene.meshes.push_back(test::meshOf("wall", test::wallModel(x0, x1, y0, y1, z), materialIndex(scene, "blue")));
    const ImageRGBA img = render(scene);
    int wall = 0, ball = 0, wallAgrees = 0, ballAgrees = 0;
    const glm::dvec3 centre(0, 0.5, 0);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const Ray ray = pixelRay(scene, x, y);
            const double tw = (z - ray.origin.z) / ray.dir.z;
            const glm::dvec3 w = ray.origin + tw * ray.dir;
            const double margin = 0.04;
            const bool onWall = w.x > x0 + margin && w.x < x1 - margin && w.y > y0 + margin && w.y < y1 - margin;
            const bool nearWall = w.x > x0 - margin && w.x < x1 + margin && w.y > y0 - margin && w.y < y1 + margin;
            const glm::dvec3 oc = ray.origin - centre;
            const double b = glm::dot(oc, ray.dir), c = glm::dot(oc, oc) - 0.6 * 0.6;
            const bool onBall = b * b - c > 0.02;
            const float* px = img.at(x, y);
            if (onWall) {
                ++wall;
                if (px[2] > 2.0f * px[0]) ++wallAgrees;
            } else if (!nearWall && onBall) {
                ++ball;
                if (px[0] > 2.0f * px[2]) ++ballAgrees;
            }
        }
    ASSERT_GT(wall, 100);
    ASSERT_GT(ball, 100);
    EXPECT_GT(double(wallAgrees) / wall, 0.97) << "the wall hides the ball behind it";
    EXPECT_GT(double(ballAgrees) / ball, 0.97) << "the ball shows beside the wall";
}

// A mesh sphere with vertex normals shades like the analytic sphere; the same mesh without them
// shows its flat faces: against the analytic picture its error is far larger.
TEST_F(MeshRender, VertexNormalsAreInterpolatedAndFacesWithoutThemAreFlat) {
    const Scene analytic = parseScene(R"(
render { width 64 height 64 slices 24 }
camera { eye 0 0.5 3  target 0 0.5 0  up 0 1 0  fov 30 }
light { direction 0.4 -0.6 -0.7  irradiance 1 1 1 }
bounds { min -1 -0.2 -1  max 1 1.2 1 }
material white { albedo 1 1 1  schlick 1 }
object ball { material white  sphere { center 0 0.5 0  radius 0.6 } }
)",
                                      "ball.scene");
    const int white = materialIndex(analytic, "white");
    auto meshed = [&](bool smooth) {
        Scene s = without(analytic, "ball");
        s.meshes.push_back(test::meshOf("ball", test::sphereModel({0, 0.5, 0}, 0.6, 32, 16, smooth), white));
        return render(s);
    };
    const ImageRGBA a = render(analytic), smooth = meshed(true), flat = meshed(false);
    double errSmooth = 0.0, errFlat = 0.0, sum = 0.0;
    int n = 0;
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x) {
            const Ray ray = pixelRay(analytic, x, y);
            const glm::dvec3 oc = ray.origin - glm::dvec3(0, 0.5, 0);
            const double b = glm::dot(oc, ray.dir), c = glm::dot(oc, oc) - 0.5 * 0.5;  // well inside the outline
            if (b * b - c <= 0.0) continue;
            const double l = luminance(a.at(x, y));
            errSmooth += std::abs(luminance(smooth.at(x, y)) - l);
            errFlat += std::abs(luminance(flat.at(x, y)) - l);
            sum += l;
            ++n;
        }
    ASSERT_GT(n, 500);
    ASSERT_GT(sum / n, 0.05);
    EXPECT_LT(errSmooth / n, 0.04 * sum / n) << "the interpolated normals do not shade like the sphere";
    EXPECT_GT(errFlat, 2.0 * errSmooth) << "the flat faces do not show";
}

// The reference renders meshes too: a lit mesh floor is rho E cos(theta) / pi, and a mesh square
// above it casts its shadow.
TEST_F(MeshRender, ReferenceRendersAMeshFloorAndItsShadow) {
    Scene scene = parseScene(R"(
render { width 48 height 32 }
camera { eye 0 1.5 1.0  target 0 0 0  up 0 1 0  fov 40 }
light { direction 0.5 -0.8660254 0  irradiance 2 2 2 }
bounds { min -2 -0.1 -2  max 2 1.6 2 }
material white { albedo 0.8 0.8 0.8  schlick 1 }
)",
                             "floor.scene");
    const int white = materialIndex(scene, "white");
    scene.meshes.push_back(test::meshOf("floor", test::floorModel(3.0), white));
    const double height = 0.4, half = 0.15;
    scene.meshes.push_back(test::meshOf("plate", test::floorModel(half, height), white));
    ReferenceOptions options;
    options.spp = 8;
    const ImageRGBA img = referenceRenderer().render(scene, options);
    const glm::dvec3 light = glm::normalize(glm::dvec3(0.5, -0.8660254, 0));
    const double expected = 0.8 * 2.0 * 0.8660254 / test::kPi;
    double litSum = 0.0, shadowSum = 0.0;
    int lit = 0, shadowed = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const Ray ray = pixelRay(scene, x, y);
            const glm::dvec3 onPlate = ray.origin + ((height - ray.origin.y) / ray.dir.y) * ray.dir;
            if (std::abs(onPlate.x) < half + 0.05 && std::abs(onPlate.z) < half + 0.05) continue;
            const glm::dvec3 p = ray.origin + (-ray.origin.y / ray.dir.y) * ray.dir;
            const glm::dvec3 q = p + light * ((height - p.y) / light.y);
            const double inside = std::max(std::abs(q.x), std::abs(q.z));
            if (inside < half - 0.04) {
                shadowSum += luminance(img.at(x, y));
                ++shadowed;
            } else if (inside > half + 0.1) {
                litSum += luminance(img.at(x, y));
                ++lit;
            }
        }
    ASSERT_GT(shadowed, 5);
    ASSERT_GT(lit, 300);
    EXPECT_NEAR(litSum / lit, expected, 0.05 * expected);
    // (Not black: the floor lights the plate's underside, which lights the shadow.)
    EXPECT_LT(shadowSum / shadowed, 0.15 * expected);
}
