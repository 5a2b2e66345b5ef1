// The sweep's commands come in named sections (engine/src/sweep/pass_recorder.hpp): their
// dispatches add up to the render's, their times to the light's and the view's, and each transport
// records only the sections it has. Tiny sizes, validation on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <string>

#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/pack.hpp>
#include <caustica/renderer.hpp>

#include "render_test.hpp"

using namespace caustica;

namespace {

Scene smallSample(bool gather) {
    Scene s = loadScene(std::string(CAUSTICA_SOURCE_DIR) + "/samples/fig4-ellipsoid.scene");
    applyOverride(s, "width", "48");
    applyOverride(s, "height", "36");
    applyOverride(s, "slices", "16");
    s.render.gather = gather;
    return s;
}

std::map<std::string, PassTime> byName(const RenderResult& r) {
    std::map<std::string, PassTime> out;
    for (const PassTime& p : r.sections) out[p.name] = p;
    return out;
}

class SweepSections : public test::RenderTest, public ::testing::WithParamInterface<bool> {};
class TransportSwitch : public test::RenderTest {};

}  // namespace

TEST_P(SweepSections, DispatchesAndTimesAddUpToTheRendersAndEachTransportHasItsSections) {
    const bool gather = GetParam();
    if (!gather && !context().atomicFloatAddSupported()) GTEST_SKIP() << "no float atomics: the forward transport cannot run";
    Renderer& renderer = this->renderer();
    RenderOptions options;
    options.passTimings = true;
    const RenderResult r = renderer.render(smallSample(gather), options);

    ASSERT_EQ(r.sections.size(), 7u);
    const std::uint64_t dispatches = std::accumulate(r.sections.begin(), r.sections.end(), std::uint64_t(0),
                                                     [](std::uint64_t n, const PassTime& p) { return n + p.dispatches; });
    EXPECT_EQ(dispatches, r.dispatches);
    const auto sections = byName(r);
    const int steppedPlanes = r.lastPlane - r.firstPlane + 1;
    ASSERT_GT(steppedPlanes, 0);
    EXPECT_EQ(sections.at("view trace").dispatches, 1u + 2u);  // the trace, the records' sort and scatter
    EXPECT_EQ(sections.at("view finish").dispatches, 1u);
    EXPECT_EQ(sections.at("view answers").dispatches, std::uint64_t(steppedPlanes));  // one indirect answer per plane
    // Forward: per plane and light the classifier, three queues and the resolve; gather: one step.
    const std::uint64_t planes = std::uint64_t(steppedPlanes);
    const std::uint64_t classify = sections.at("light classify").dispatches, steps = sections.at("light steps").dispatches,
                        resolve = sections.at("light resolve").dispatches;
    if (gather) {
        EXPECT_EQ(classify, 0u);
        EXPECT_EQ(resolve, 0u);
        EXPECT_LE(steps, planes);
        EXPECT_GT(steps, 0u);
    } else {
        EXPECT_LE(classify, planes);
        EXPECT_GT(classify, 0u);
        // An indirect dispatch per queue, light and plane, whether the queue holds rays or not.
        EXPECT_EQ(steps, 3u * planes * smallSample(gather).lights.size());
        EXPECT_LE(resolve, planes);
        EXPECT_GT(resolve, 0u);
    }
    EXPECT_EQ(r.lightLedger.empty(), gather);  // only the forward transport books what it drops

    if (!r.gpuTimeAvailable()) GTEST_SKIP() << "no timestamps on this queue";
    double light = 0.0, view = 0.0;
    for (const PassTime& p : r.sections) {
        EXPECT_GE(p.ms, 0.0) << p.name;
        (p.name.rfind("light", 0) == 0 ? light : view) += p.ms;
    }
    EXPECT_DOUBLE_EQ(light, r.lightMs);
    EXPECT_DOUBLE_EQ(view, r.viewMs);
    EXPECT_LE(r.lightMs + r.viewMs, r.gpuMs * 1.001 + 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Transports, SweepSections, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& info) { return info.param ? "Gather" : "Forward"; });

// One renderer switching transports (the viewer's `gather` toggle): each transport binds its own
// buffers again, so the forward image after a gather render is the forward image before it.
TEST_F(TransportSwitch, OneRendererSwitchesBetweenTheTransports) {
    if (!context().atomicFloatAddSupported()) GTEST_SKIP() << "no float atomics: the forward transport cannot run";
    Renderer& renderer = this->renderer();
    const ImageRGBA forward = renderer.render(smallSample(false)).image;
    const ImageRGBA gather = renderer.render(smallSample(true)).image;
    const ImageRGBA again = renderer.render(smallSample(false)).image;
    ASSERT_EQ(forward.pixels.size(), again.pixels.size());
    double differs = 0.0, repeat = 0.0, sum = 0.0;
    for (std::size_t i = 0; i < forward.pixels.size(); ++i) {
        differs = std::max(differs, double(std::abs(forward.pixels[i] - gather.pixels[i])));
        repeat = std::max(repeat, double(std::abs(forward.pixels[i] - again.pixels[i])));
        sum += forward.pixels[i];
    }
    ASSERT_GT(sum, 0.0);
    EXPECT_GT(differs, 1e-3) << "the gather transport should not give the forward image";
    EXPECT_LT(repeat, 1e-4) << "the forward image changed after a gather render";  // float atomics' order only
}

TEST(LightTransport, TheFrameCarriesTheTransportItWasGiven) {
    gpu::FrameParams frame{};
    for (LightTransportKind kind : {LightTransportKind::Gather, LightTransportKind::Forward}) {
        setLightTransport(frame, kind);
        EXPECT_EQ(lightTransportOf(frame), kind);
    }
    EXPECT_EQ(frame.transport, float(gpu::LIGHT_SPLAT));
}
