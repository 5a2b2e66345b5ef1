// The sweep's plan on its own, without Vulkan: which planes are stepped and which light texels
// each pass runs over, checked against what the passes rely on.
#include <gtest/gtest.h>

#include <string>

#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/pack.hpp>
#include <caustica/sweep/plan.hpp>

#include "param_test.hpp"

using namespace caustica;

namespace {

struct Planned {
    gpu::FrameParams frame;
    PackedScene packed;
};

Planned sample(const std::string& name, int slices = 48) {
    Scene s = loadScene(std::string(CAUSTICA_SOURCE_DIR) + "/samples/" + name + ".scene");
    applyOverride(s, "width", "64");
    applyOverride(s, "height", "48");
    applyOverride(s, "slices", std::to_string(slices));
    return {makeFrameParams(s), packScene(s)};
}

bool inside(const TexelRect& inner, const TexelRect& outer) {
    return inner.empty() || (inner.x0 >= outer.x0 && inner.y0 >= outer.y0 && inner.x1 <= outer.x1 && inner.y1 <= outer.y1);
}

}  // namespace

TEST(SweepPlan, RectsCombineAsSetsOfTexels) {
    const TexelRect a{2, 3, 6, 8}, b{4, 1, 9, 5};
    EXPECT_EQ(a.area(), 20u);
    const TexelRect u = unite(a, b), i = intersect(a, b);
    EXPECT_EQ(u.x0, 2u);
    EXPECT_EQ(u.y0, 1u);
    EXPECT_EQ(u.x1, 9u);
    EXPECT_EQ(u.y1, 8u);
    EXPECT_EQ(i.area(), 2u * 2u);
    EXPECT_TRUE(i.contains(4, 3));
    EXPECT_FALSE(i.contains(6, 3));
    EXPECT_TRUE(intersect(a, TexelRect{7, 7, 9, 9}).empty());
    EXPECT_EQ(unite(TexelRect{}, b).area(), b.area());
}

TEST(SweepPlan, StepsOnlyThePlanesAroundTheObjects) {
    const Planned p = sample("fig4-ellipsoid");
    const SweepPlan all = planSweep(p.frame, p.packed, SweepSkips{.emptyPlanes = false}, true, true);
    EXPECT_EQ(all.firstPlane, 1);
    EXPECT_EQ(all.lastPlane, 47);
    const SweepPlan skipped = planSweep(p.frame, p.packed, SweepSkips{}, true, true);
    EXPECT_GT(skipped.firstPlane, 1);  // the camera looks down on the scene from beyond the bounds
    EXPECT_LE(skipped.lastPlane, 47);
    ASSERT_EQ(skipped.lights.size(), 1u);
    EXPECT_EQ(skipped.lights[0].stepped.size(), 48u);
}

// Straight light: the stepped texels only grow from plane to plane (light_straight.comp finds
// where a ray is taken over by a binary search), hold every resolved texel, and cover a small part
// of what the sweep steps without it; every resolved texel lies in the swept ones.
namespace {
class PlannedSample : public ::testing::TestWithParam<const char*> {};
}  // namespace

TEST_P(PlannedSample, StraightLightStepsOnlyTheTexelsNearGlass) {
    const char* name = GetParam();
    const Planned p = sample(name);
    const SweepPlan straight = planSweep(p.frame, p.packed, SweepSkips{}, true, true);
    const SweepPlan stepped = planSweep(p.frame, p.packed, SweepSkips{.straightLight = false}, true, true);
    EXPECT_TRUE(straight.straightLight) << name;
    EXPECT_FALSE(stepped.straightLight) << name;
    std::uint64_t areaStraight = 0, areaStepped = 0;
    const LightPlan& a = straight.lights[0];
    for (std::size_t j = 1; j < a.stepped.size(); ++j) {
        EXPECT_TRUE(inside(a.stepped[j - 1], a.stepped[j])) << name << " plane " << j;
        EXPECT_TRUE(inside(a.resolved[j], a.stepped[j])) << name << " plane " << j;
        EXPECT_TRUE(inside(a.resolved[j], a.swept[j])) << name << " plane " << j;
        if (int(j) >= straight.firstPlane && int(j) <= straight.lastPlane) {
            areaStraight += a.stepped[j].area();
            areaStepped += stepped.lights[0].stepped[j].area();
        }
    }
    EXPECT_LT(areaStraight, areaStepped) << name;
    // Receivers that look the light up need every swept texel resolved: no straight light.
    EXPECT_FALSE(planSweep(p.frame, p.packed, SweepSkips{}, true, false).straightLight) << name;
    EXPECT_FALSE(planSweep(p.frame, p.packed, SweepSkips{}, false, true).straightLight) << name;
}

INSTANTIATE_TEST_SUITE_P(SweepPlan, PlannedSample, ::testing::Values("fig4-ellipsoid", "fig5-perturbed", "fig6-vessel"),
                         [](const ::testing::TestParamInfo<const char*>& info) { return test::caseName(info.param); });

// Without straight light the rays that may have been refracted by now stay stepped: the stepped
// texels hold the swept ones of the plane and the one before (the sources), and each plane's
// resolved texels are its swept ones.
TEST(SweepPlan, WithoutStraightLightEverySweptTexelIsStepped) {
    const Planned p = sample("fig6-vessel");
    const SweepPlan plan = planSweep(p.frame, p.packed, SweepSkips{.straightLight = false}, true, true);
    const LightPlan& l = plan.lights[0];
    for (std::size_t j = 1; j < l.stepped.size(); ++j) {
        EXPECT_TRUE(inside(l.sources[j], l.stepped[j])) << j;
        EXPECT_TRUE(inside(l.swept[j], l.sources[j])) << j;
        EXPECT_EQ(l.resolved[j].area(), l.swept[j].area()) << j;
    }
}
