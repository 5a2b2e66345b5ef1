// Leaving work out must not change the picture: the shaders specialized to a scene's features,
// the planes in front of and behind the objects, and the view rays that meet no object's box,
// each against the general sweep that does all of it, per sample and on scenes made to switch
// single features off. Tiny sizes, validation on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <tuple>
#include <vector>

#include <fmt/format.h>

#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/features.hpp>
#include <caustica/renderer.hpp>

#include "param_test.hpp"
#include "render_test.hpp"

using namespace caustica;

namespace {

Scene sample(const std::string& name, int width = 96, int height = 72, int slices = 32) {
    Scene s = loadScene(std::string(CAUSTICA_SOURCE_DIR) + "/samples/" + name + ".scene");
    applyOverride(s, "width", std::to_string(width));
    applyOverride(s, "height", std::to_string(height));
    applyOverride(s, "slices", std::to_string(slices));
    return s;
}

RenderOptions general() {
    RenderOptions o;
    o.specialize = false;
    o.skipEmptyPlanes = false;
    o.skipEmptyPixels = false;
    o.skipLightOutsideBounds = false;
    o.skipInvisibleLight = false;
    o.skipStraightLight = false;
    return o;
}

struct Difference {
    double maxAbs = 0.0;   // largest per-channel difference
    double meanAbs = 0.0;  // mean over all channels
    double peak = 0.0;     // largest value of the reference, for scale
    double maxAbsInlier = 0.0;  // largest difference once the `outliers` largest pixels are left out
    std::size_t outliers = 0;
};

Difference compare(const ImageRGBA& a, const ImageRGBA& b) {
    Difference d;
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    if (a.pixels.size() != b.pixels.size()) return d;
    for (std::size_t i = 0; i < a.pixels.size(); ++i) {
        EXPECT_TRUE(std::isfinite(a.pixels[i]) && std::isfinite(b.pixels[i]));
        const double e = std::abs(double(a.pixels[i]) - double(b.pixels[i]));
        d.maxAbs = std::max(d.maxAbs, e);
        d.meanAbs += e;
        d.peak = std::max(d.peak, double(std::abs(a.pixels[i])));
    }
    d.meanAbs /= double(a.pixels.size());
    // Per pixel, the largest channel difference; the largest few pixels are set aside.
    std::vector<double> perPixel(a.pixels.size() / 4, 0.0);
    for (std::size_t i = 0; i < a.pixels.size(); ++i)
        perPixel[i / 4] = std::max(perPixel[i / 4], std::abs(double(a.pixels[i]) - double(b.pixels[i])));
    std::sort(perPixel.begin(), perPixel.end(), std::greater<>());
    d.outliers = std::max<std::size_t>(2, perPixel.size() / 1000);
    d.maxAbsInlier = perPixel.size() > d.outliers ? perPixel[d.outliers] : 0.0;
    return d;
}

// Float tolerance: the specialized shaders evaluate the same expressions, but constant folding,
// a ray stepped over empty planes in one step instead of many, and light carried over fewer
// planes round differently. A caustic's bright texels are where that shows most. A view ray
// reflected several times inside glass is chaotic (where it ends moves with the last bit of
// where it started), so the largest few pixels (two, or one in a thousand) are exempt from the
// per-pixel bound; the mean bound covers them.
void expectSame(const ImageRGBA& reference, const ImageRGBA& image, const std::string& what) {
    const Difference d = compare(reference, image);
    EXPECT_LE(d.meanAbs, 1e-4 * std::max(1.0, d.peak)) << what << ": mean difference " << d.meanAbs;
    EXPECT_LE(d.maxAbsInlier, 2e-3 * std::max(1.0, d.peak))
        << what << ": largest difference " << d.maxAbsInlier << " beyond the " << d.outliers
        << " largest pixels (largest of all " << d.maxAbs << ", peak " << d.peak << ")";
}

class Specialization : public test::RenderTest {
protected:
    // The suite's renderer (render_test.hpp): its pipeline cache keeps the general and every
    // specialized pipeline, so each is compiled once per suite (lavapipe compiles slowly).
    RenderResult render(const Scene& scene, const RenderOptions& options) { return renderer().render(scene, options); }
};

class SampleSpecialization : public Specialization, public ::testing::WithParamInterface<const char*> {};

}  // namespace

TEST_P(SampleSpecialization, SpecializedEqualsGeneral) {
    const Scene scene = sample(GetParam());
    const RenderResult reference = render(scene, general());
    const RenderResult specialized = render(scene, RenderOptions{});
    EXPECT_EQ(reference.specialization, "");
    EXPECT_NE(specialized.specialization, "");
    expectSame(reference.image, specialized.image, GetParam());
}

namespace {
// A wax floor (a coat over a scattering medium) lit at 30 degrees, under a dim environment.
std::string coatedFloor(const std::string& material, double env) {
    return fmt::format(R"(
render {{ width 64 height 48 slices 16 }}
camera {{ eye 0 3 1.2  target 0 0 0  up 0 1 0  fov 30 }}
light {{ direction 0 -0.8660254 -0.5  irradiance 2 2 2 }}
environment {{ radiance {} {} {} }}
bounds {{ min -1.5 -0.1 -1.5  max 1.5 0.5 1.5 }}
material floor {{ {} }}
object floor {{ material floor  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                       env, env, env, material);
}
}  // namespace

// The specialization leaves the layered code out of scenes without coats and keeps it (the same
// image as the general shaders) in a scene with one.
TEST_F(Specialization, CoatedReceiversSpecializedEqualGeneral) {
    const Scene coated = parseScene(coatedFloor("albedo 0.9 0.8 0.6  subsurface 1  coat 1.4", 0.3), "floor.scene");
    EXPECT_TRUE(deriveFeatures(coated).hasCoated);
    EXPECT_FALSE(deriveFeatures(parseScene(coatedFloor("albedo 0.5 0.5 0.5", 0.0), "floor.scene")).hasCoated);
    const ImageRGBA a = render(coated, general()).image, b = render(coated, RenderOptions{}).image;
    expectSame(a, b, "coated floor");
    // And the coat does show: the same floor specialized as uncoated (the constant off) differs.
    const Scene plain = parseScene(coatedFloor("albedo 0.9 0.8 0.6", 0.3), "floor.scene");
    const ImageRGBA c = render(plain, RenderOptions{}).image;
    double differs = 0.0;
    for (std::size_t i = 0; i < a.pixels.size(); ++i) differs = std::max(differs, double(std::abs(a.pixels[i] - c.pixels[i])));
    EXPECT_GT(differs, 0.01);
}

namespace {
// A smoke slab over a floor, a glowing ball in it, lit at 30 degrees.
std::string mediaScene(const std::string& smoke) {
    return fmt::format(R"(
render {{ width 48 height 36 slices 24 }}
camera {{ eye 0 1.6 2.2  target 0 0.3 0  up 0 1 0  fov 40 }}
light {{ direction 0.5 -0.8660254 -0.3  irradiance 2 2 2 }}
bounds {{ min -1.2 -0.05 -1.2  max 1.2 1 1.2 }}
material smoke {{ {} }}
material glow {{ ior 1.2  emission 0.6 0.3 0.1 }}
material floor {{ albedo 0.8 0.8 0.8 }}
object smoke {{ material smoke  intersect {{ plane {{ point 0 0.7 0  normal 0 1 0 }}  plane {{ point 0 0.2 0  normal 0 -1 0 }} }} }}
object glow {{ material glow  sphere {{ center 0.3 0.45 0  radius 0.15 }} }}
object floor {{ material floor  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                       smoke);
}
}  // namespace

// The media are compiled out of scenes without them and kept (the same image as the general
// shaders) in a scene with a scattering and an emitting one.
TEST_F(Specialization, MediaSpecializedEqualGeneral) {
    const Scene media = parseScene(mediaScene("absorption 0.2 0.2 0.2  scattering 1.5 1 0.5  phase 0.4"), "media.scene");
    EXPECT_TRUE(deriveFeatures(media).hasScattering);
    EXPECT_TRUE(deriveFeatures(media).hasEmission);
    const RenderResult a = render(media, general()), b = render(media, RenderOptions{});
    EXPECT_EQ(b.viewRecordsDropped, 0u);
    expectSame(a.image, b.image, "smoke and glow");
    // And the smoke does show: the same scene with a clear medium differs (the general shaders:
    // no other pipeline to compile).
    const ImageRGBA c = render(parseScene(mediaScene("ior 1"), "clear.scene"), general()).image;
    double differs = 0.0;
    for (std::size_t i = 0; i < a.image.pixels.size(); ++i)
        differs = std::max(differs, double(std::abs(a.image.pixels[i] - c.pixels[i])));
    EXPECT_GT(differs, 0.01);
}

// Transfer functions and the graded march are compiled out of scenes without them
// (SPEC_HAS_TRANSFER); in a scene with them the specialized shaders give the general image, and
// the transfer function does show: the same scene without its block differs.
TEST_F(Specialization, TransferScenesSpecializedEqualGeneral) {
    for (const char* name : {"inner-structure", "grin-rod"}) {
        const Scene scene = sample(name, 64, 48, 24);
        ASSERT_TRUE(deriveFeatures(scene).hasTransfer) << name;
        const ImageRGBA a = render(scene, general()).image, b = render(scene, RenderOptions{}).image;
        expectSame(a, b, name);
        Scene plain = scene;
        for (Material& m : plain.materials) m.transfer = {};
        EXPECT_FALSE(deriveFeatures(plain).hasTransfer);
        const ImageRGBA c = render(plain, RenderOptions{}).image;
        double differs = 0.0;
        for (std::size_t i = 0; i < a.pixels.size(); ++i) differs = std::max(differs, double(std::abs(a.pixels[i] - c.pixels[i])));
        EXPECT_GT(differs, 0.01) << name;
    }
}

// The general sweep with one optimisation switched on, for each sample and each optimisation.
namespace {

const char* const kOptimisations[] = {"specialize", "skipEmptyPlanes", "skipEmptyPixels", "skipLightOutsideBounds",
                                      "skipInvisibleLight", "skipStraightLight"};

class SampleOptimisation : public Specialization,
                           public ::testing::WithParamInterface<std::tuple<const char*, int>> {};

}  // namespace

TEST_P(SampleOptimisation, EachOptimisationAloneKeepsTheImage) {
    const auto [name, which] = GetParam();
    const Scene scene = sample(name, 48, 36, 16);
    const RenderResult reference = render(scene, general());
    RenderOptions o = general();
    bool* flags[] = {&o.specialize, &o.skipEmptyPlanes, &o.skipEmptyPixels, &o.skipLightOutsideBounds,
                     &o.skipInvisibleLight, &o.skipStraightLight};
    *flags[which] = true;
    expectSame(reference.image, render(scene, o).image, fmt::format("{} with {}", name, kOptimisations[which]));
}

// The view rays traced through the whole sweep in one dispatch, their light answered by records
// on the planes, give the picture of the per-plane view pass (kept as this oracle).
TEST_P(SampleSpecialization, TracedViewRaysEqualThePerPlaneViewPass) {
    const Scene scene = sample(GetParam());
    RenderOptions perPlane;
    perPlane.perPlaneView = true;
    const RenderResult oracle = render(scene, perPlane);
    const RenderResult traced = render(scene, RenderOptions{});
    EXPECT_EQ(oracle.viewRecords, 0u);
    EXPECT_GT(traced.viewRecords, 0u) << "the samples have glass in view: highlights are records";
    EXPECT_EQ(traced.viewRecordsDropped, 0u);
    expectSame(oracle.image, traced.image, GetParam());
}

// The light texels outside the bounds' cross-section with each plane are not swept: for every
// sample a large part of the sheared grids (their union over the planes covers much more than one
// cross-section); with the option off every texel is.
TEST_P(SampleSpecialization, SweepsOnlyTheLightTexelsNearTheBounds) {
    const char* name = GetParam();
    const Scene scene = sample(name, 48, 36, 16);
    RenderOptions o = general();
    const RenderResult all = render(scene, o);
    EXPECT_EQ(all.lightTexelsSwept, all.lightTexelsInGrid) << name;
    o.skipLightOutsideBounds = true;
    const RenderResult part = render(scene, o);
    EXPECT_EQ(part.lightTexelsInGrid, all.lightTexelsInGrid) << name;
    const double fraction = double(part.lightTexelsSwept) / double(part.lightTexelsInGrid);
    std::printf("[specialization] %s: %.2f of the light texels swept\n", name, fraction);
    EXPECT_LT(fraction, 0.8) << name;
    EXPECT_GT(fraction, 0.05) << name;
    // The paper's gather transport reads its neighbours on the plane before: the same image too.
    Scene gather = scene;
    gather.render.gather = true;
    o.skipLightOutsideBounds = false;
    const RenderResult gatherAll = render(gather, o);
    o.skipLightOutsideBounds = true;
    expectSame(gatherAll.image, render(gather, o).image, fmt::format("{} gather", name));
}

INSTANTIATE_TEST_SUITE_P(Samples, SampleSpecialization, ::testing::Values("fig4-ellipsoid", "fig5-perturbed", "fig6-vessel"),
                         [](const ::testing::TestParamInfo<const char*>& info) { return test::caseName(info.param); });

INSTANTIATE_TEST_SUITE_P(Samples, SampleOptimisation,
                         ::testing::Combine(::testing::Values("fig4-ellipsoid", "fig5-perturbed", "fig6-vessel"),
                                            ::testing::Range(0, 6)),
                         [](const ::testing::TestParamInfo<std::tuple<const char*, int>>& info) {
                             return test::caseName(std::get<0>(info.param)) + "_" + kOptimisations[std::get<1>(info.param)];
                         });

// The samples leave some constants on; these scenes switch them off one at a time.
namespace {

struct FeaturelessCase {
    const char* name;
    int index;  // in the messages and the scene's file name
    const char* text;
};

class FeaturelessScene : public Specialization, public ::testing::WithParamInterface<FeaturelessCase> {};

}  // namespace

TEST_P(FeaturelessScene, FeaturelessScenesEqualGeneral) {
    const FeaturelessCase& c = GetParam();
    const Scene scene = parseScene(c.text, fmt::format("featureless{}.scene", c.index));
    const SceneFeatures f = deriveFeatures(scene);
    EXPECT_FALSE(f.csg());
    EXPECT_EQ(f.maxPerturbations, 0);
    expectSame(render(scene, general()).image, render(scene, RenderOptions{}).image,
               fmt::format("scene {}: {}", c.index, describe(f)));
}

INSTANTIATE_TEST_SUITE_P(
    Specialization, FeaturelessScene,
    ::testing::Values(
        // Opaque only: no media, no tree, no perturbations; a sphere floating above a floor, with
        // sky around it (empty pixels) and planes in front of and behind it.
        FeaturelessCase{"OpaqueOnly", 0, R"(render { width 48 height 36 slices 16 }
camera { eye 0 1.2 3  target 0 0.4 0  fov 40 }
light { direction -0.3 -1 -0.5  irradiance 2 2 2 }
environment { radiance 0.1 0.2 0.3 }
bounds { min -1.5 -0.05 -1.5  max 1.5 1.2 1.5 }
material white { albedo 0.8 0.8 0.8  schlick 0.5 }
object ball { material white  sphere { center 0 0.5 0  radius 0.3 } }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)"},
        // Transparent, index 1, absorbing: media without refraction.
        FeaturelessCase{"AbsorbingMediumOfIndexOne", 1, R"(render { width 48 height 36 slices 16 }
camera { eye 0 1.2 3  target 0 0.4 0  fov 40 }
light { direction -0.3 -1 -0.5  irradiance 2 2 2 }
bounds { min -1.5 -0.05 -1.5  max 1.5 1.2 1.5 }
material tint { ior 1  absorption 3 1 0.2 }
material white { albedo 0.8 0.8 0.8 }
object ball { material tint  sphere { center 0 0.5 0  radius 0.35 } }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)"},
        // Glass without absorption, two lights.
        FeaturelessCase{"ClearGlassUnderTwoLights", 2, R"(render { width 48 height 36 slices 16 }
camera { eye 0 1.2 3  target 0 0.4 0  fov 40 }
light { direction -0.3 -1 -0.5  irradiance 2 2 2 }
light { direction 0.4 -1 -0.2  irradiance 1 0.5 0.5 }
environment { radiance 0.05 0.05 0.05 }
bounds { min -1.5 -0.05 -1.5  max 1.5 1.2 1.5 }
material glass { ior 1.5 }
material white { albedo 0.8 0.8 0.8 }
object ball { material glass  ellipsoid { center 0 0.5 0  radii 0.4 0.3 0.3 } }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)"}),
    test::NamedCase{});

// The floor's box is a thin slab, so the planes in front of it and the sky are skipped.
TEST_F(Specialization, SkipsPlanesAndPixelsTheSceneCannotShow) {
    const Scene scene = sample("fig4-ellipsoid", 64, 48, 64);
    const RenderResult all = render(scene, general());
    EXPECT_EQ(all.firstPlane, 1);
    EXPECT_EQ(all.lastPlane, 63);
    const RenderResult skipped = render(scene, RenderOptions{});
    EXPECT_GT(skipped.firstPlane, 1);
    EXPECT_LE(skipped.lastPlane, 63);
    EXPECT_LT(skipped.dispatches, all.dispatches);
}

namespace {

struct InvisibleLightCase {
    const char* name;  // of the test case
    const char* what;  // in the messages
    const char* extra;  // the scene's objects besides the floor and the ball in view
    double maxFraction;  // swept with the option, against without it
};

class InvisibleLight : public Specialization, public ::testing::WithParamInterface<InvisibleLightCase> {};

}  // namespace

// Light that nothing visible receives is not swept: a narrow view of a wide floor, with a ball in
// view and one far outside it. Without refraction in view, only the texel columns that meet the
// view frustum (or can still be refracted) are swept, and the picture is the same. A glass ball
// above the view keeps its columns (its caustic lands in view) and every texel from the planes
// where light may have been refracted on; one in view keeps every texel.
TEST_P(InvisibleLight, SkipsLightThatNothingVisibleReceives) {
    const std::string base = R"(render { width 48 height 36 slices 24 }
camera { eye 0 1.0 2.5  target 0 0 0  fov 25 }
light { direction -0.3 -1 -0.4  irradiance 2 2 2 }
environment { radiance 0.1 0.1 0.1 }
bounds { min -3 -0.05 -3  max 3 1.5 3 }
material white { albedo 0.8 0.8 0.8  schlick 0.5 }
material glass { ior 1.5 }
object ball { material white  sphere { center 0 0.3 0  radius 0.3 } }
object floor { material white  plane { point 0 0 0  normal 0 1 0 } }
)";
    const InvisibleLightCase& c = GetParam();
    const std::string extra = c.extra;
    const Scene scene = parseScene(base + extra, "invisible-light.scene");
    RenderOptions o;
    o.skipStraightLight = false;  // every swept texel is stepped, so the counts compare
    o.skipInvisibleLight = false;
    const RenderResult all = render(scene, o);
    o.skipInvisibleLight = true;
    const RenderResult part = render(scene, o);
    const double fraction = double(part.lightTexelsSwept) / double(all.lightTexelsSwept);
    std::printf("[specialization] %s: %.3f of the light texels near the bounds swept\n", c.what, fraction);
    EXPECT_LE(fraction, c.maxFraction) << c.what;
    if (extra.find("near") != std::string::npos) EXPECT_EQ(part.lightTexelsSwept, all.lightTexelsSwept) << c.what;
    expectSame(all.image, part.image, c.what);
}

INSTANTIATE_TEST_SUITE_P(
    Specialization, InvisibleLight,
    ::testing::Values(InvisibleLightCase{"OpaqueBallOutOfView", "opaque ball out of view",
                                         "object far { material white  sphere { center 2 0.3 -2  radius 0.3 } }\n", 0.8},
                      // Above the view, its caustic on the floor in view.
                      InvisibleLightCase{"GlassBallOutOfView", "glass ball out of view",
                                         "object lens { material glass  sphere { center 0.3 1.3 0.2  radius 0.15 } }\n", 1.0},
                      InvisibleLightCase{"GlassBallInView", "glass ball in view",
                                         "object near { material glass  sphere { center -0.4 0.3 0.3  radius 0.15 } }\n", 1.0}),
    test::NamedCase{});

TEST_F(Specialization, PassTimingsSplitTheSweep) {
    if (!context().timestampsSupported()) GTEST_SKIP() << "no timestamps on this queue";
    const Scene scene = sample("fig4-ellipsoid", 32, 24, 16);
    RenderOptions o;
    o.passTimings = true;
    o.firstSubmissionPlanes = 3;  // several submissions
    const RenderResult r = render(scene, o);
    EXPECT_GT(r.lightMs, 0.0);
    EXPECT_GT(r.viewMs, 0.0);
    EXPECT_LE(r.lightMs + r.viewMs, r.gpuMs * 1.05 + 0.1);
    const RenderResult plain = render(scene, RenderOptions{});
    EXPECT_LT(plain.lightMs, 0.0);
    EXPECT_LT(plain.viewMs, 0.0);
}
