// Automatic quality (caustica/quality.hpp): the convergence order recovered from sequences of known
// order, the time model fitted to given times and the budget's choice made with it, the error
// chooser on a ball lens measured against a much finer sweep, and `quality auto`, `--error` and
// `--budget` as the scene language and the command line take them.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <string>
#include <vector>


#include <fmt/format.h>
#include <gtest/gtest.h>

#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/quality.hpp>

#include "cli_test.hpp"
#include "render_test.hpp"
#include "view_session.hpp"

namespace fs = std::filesystem;

namespace caustica::test {
namespace {

// ---- the convergence order -------------------------------------------------------------------------

class QualityOrder : public ::testing::TestWithParam<double> {};

// Differences of a sequence I(r) = I* + C r^-p between r and 2r are C r^-p (1 - 2^-p): the fit gives
// p back, and the error it estimates at r is C r^-p.
TEST_P(QualityOrder, RecoveredFromDifferencesOfKnownOrder) {
    const double p = GetParam(), c = 0.3;
    std::vector<double> r = {2.0, 4.0, 8.0}, d;
    for (double x : r) d.push_back(c * std::pow(x, -p) * (1.0 - std::pow(2.0, -p)));
    const ConvergenceEstimate e = fitConvergence(r, d, 2.0);
    EXPECT_TRUE(e.measured);
    EXPECT_NEAR(e.order, p, 1e-9);
    for (double x : {1.0, 3.0, 32.0}) EXPECT_NEAR(e.errorAt(x), c * std::pow(x, -p), 1e-9 * c);
}

// The same from images I_k = I* + C h_k^p (h = 1/r, I* and C varying over the image), measured with
// the chooser's own metric (mean relative error); the estimated error of each image is its error
// against I*.
TEST_P(QualityOrder, RecoveredFromImagesOfKnownOrder) {
    const double p = GetParam();
    const int w = 24, h = 16;
    auto image = [&](double refinement) {
        ImageRGBA img(w, h);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int ch = 0; ch < 3; ++ch) {
                    const double exact = 0.5 + 0.4 * std::sin(0.3 * x + 0.7 * y + ch);
                    const double c = 0.01 * (1.0 + 0.5 * std::cos(0.2 * x - 0.4 * y));
                    img.at(x, y)[ch] = float(exact + c * std::pow(refinement, -p));
                }
        return img;
    };
    std::vector<double> r = {4.0, 8.0, 16.0, 32.0};
    std::vector<ImageRGBA> renders;
    for (double x : r) renders.push_back(image(x));
    const ConvergenceEstimate e = estimateConvergence(renders, r);
    EXPECT_TRUE(e.measured);
    EXPECT_NEAR(e.order, p, 0.05 * p);
    const ImageRGBA exact = image(1e30);
    for (double x : {4.0, 16.0}) {
        const double truth = renderDifference(image(x), exact);
        EXPECT_NEAR(e.errorAt(x), truth, 0.1 * truth) << "refinement " << x;
    }
}

INSTANTIATE_TEST_SUITE_P(Orders, QualityOrder, ::testing::Values(0.5, 1.0, 2.0),
                         [](const ::testing::TestParamInfo<double>& i) {
                             return "p" + std::to_string(int(std::lround(i.param * 10)));
                         });

// Differences that do not fall give no order: one is assumed, and the estimate says so.
TEST(QualityConvergence, DifferencesThatDoNotFallAssumeAnOrder) {
    const ConvergenceEstimate e = fitConvergence({4.0, 8.0}, {0.02, 0.03}, 2.0);
    EXPECT_FALSE(e.measured);
    EXPECT_EQ(e.order, kAssumedOrder);
    // Anchored at the finest difference: the error there is at least that difference.
    EXPECT_GT(e.errorAt(8.0), 0.03);
    const ConvergenceEstimate still = fitConvergence({4.0, 8.0}, {0.0, 0.0}, 2.0);
    EXPECT_EQ(still.errorAt(4.0), 0.0);
    EXPECT_THROW(fitConvergence({4.0}, {0.1}, 2.0), std::invalid_argument);
    EXPECT_THROW(fitConvergence({4.0, 8.0}, {0.1, -1.0}, 2.0), std::invalid_argument);
}

// The cheapest level whose estimated error meets the target; the next cheaper one does not.
TEST(QualityConvergence, ErrorChoiceIsTheCheapestThatMeetsTheTarget) {
    ConvergenceEstimate e;
    e.order = 0.7;
    e.coefficient = 0.05;
    for (double target : {0.04, 0.01, 0.003}) {
        const LevelChoice c = chooseLevelForError(e, target);
        ASSERT_FALSE(c.fellBack) << target;
        EXPECT_LE(e.errorAt(qualityRefinement(c.level)), target);
        if (c.level > kMinQualityLevel) EXPECT_GT(e.errorAt(qualityRefinement(c.level - 1)), target);
    }
    const LevelChoice unreachable = chooseLevelForError(e, 1e-9);
    EXPECT_TRUE(unreachable.fellBack);
    EXPECT_EQ(unreachable.level, kMaxQualityLevel);
}

// ---- the ladder and the time model -------------------------------------------------------------------

TEST(QualityLadder, LevelsGrowAndStayInTheLanguagesLimits) {
    QualitySetting previous = qualityLevel(kMinQualityLevel);
    EXPECT_EQ(previous.slices, 16);
    for (int level = kMinQualityLevel + 1; level <= kMaxQualityLevel; ++level) {
        const QualitySetting s = qualityLevel(level);
        EXPECT_GT(s.slices, previous.slices);
        EXPECT_GE(s.lightScale, previous.lightScale);
        EXPECT_LE(s.slices, kMaxSlices);
        EXPECT_LE(s.lightScale, kMaxLightScale);
        EXPECT_GE(s.filter, 1.0);
        EXPECT_GE(s.filter, s.lightScale - 1e-12);  // the filter spans at least an image pixel
        previous = s;
    }
    EXPECT_EQ(qualityLevel(kMaxQualityLevel).slices, kMaxSlices);
}

SweepWork workOf(int level) {
    // A sweep of 96x72 pixels that steps 80 % of its planes, and 2000 light texels per plane at light_scale 1.
    const QualitySetting s = qualityLevel(level);
    return {96.0 * 72.0 * 0.8 * s.slices, 2000.0 * s.lightScale * s.lightScale * s.slices};
}

// Times made from known coefficients give those coefficients back.
TEST(QualityTime, ModelFittedToGivenTimesRecoversItsCoefficients) {
    const TimeModel truth{3.0, 2e-6, 5e-5};
    std::vector<TimeSample> samples;
    for (int level : {4, 6, 8}) samples.push_back({workOf(level), truth.predict(workOf(level))});
    const TimeModel m = fitTimeModel(samples);
    EXPECT_NEAR(m.constantMs, truth.constantMs, 1e-6);
    EXPECT_NEAR(m.msPerPixelPlane, truth.msPerPixelPlane, 1e-12);
    EXPECT_NEAR(m.msPerLightTexelPlane, truth.msPerLightTexelPlane, 1e-10);
    // Two samples: the two work terms through the origin.
    const TimeModel two = fitTimeModel({samples[0], samples[2]});
    EXPECT_EQ(two.constantMs, 0.0);
    for (auto& s : {samples[0], samples[2]}) EXPECT_NEAR(two.predict(s.work), s.ms, 1e-9 * s.ms);
    // Never a negative coefficient, even where the exact fit would need one.
    const TimeModel odd = fitTimeModel({{workOf(4), 50.0}, {workOf(8), 10.0}});
    EXPECT_GE(odd.constantMs, 0.0);
    EXPECT_GE(odd.msPerPixelPlane, 0.0);
    EXPECT_GE(odd.msPerLightTexelPlane, 0.0);
    EXPECT_THROW(fitTimeModel({}), std::invalid_argument);
}

// The work of another setting scaled from a measured one: pixel-planes with the slices, light
// texel-planes with the slices and light_scale squared.
TEST(QualityTime, WorkScalesWithSlicesAndLightTexels) {
    const SweepWork at6 = predictedWork(qualityLevel(6), workOf(8), qualityLevel(8));
    EXPECT_NEAR(at6.pixelPlanes, workOf(6).pixelPlanes, 1e-9 * workOf(6).pixelPlanes);
    EXPECT_NEAR(at6.lightTexelPlanes, workOf(6).lightTexelPlanes, 1e-9 * workOf(6).lightTexelPlanes);
}

class QualityBudget : public ::testing::TestWithParam<double> {};

// The model fitted to injected times of two calibration levels; the choice's modelled time is within
// the budget and the next level's is not.
TEST_P(QualityBudget, ChoiceFitsAndTheNextStepUpDoesNot) {
    const double budget = GetParam();
    const TimeModel measured{4.0, 1.5e-6, 3e-5};
    const TimeModel m = fitTimeModel({{workOf(4), measured.predict(workOf(4))}, {workOf(8), measured.predict(workOf(8))}});
    auto predict = [&](int level) { return m.predict(workOf(level)); };
    const LevelChoice c = chooseLevelForBudget(predict, budget);
    ASSERT_FALSE(c.fellBack);
    EXPECT_LE(predict(c.level), budget);
    EXPECT_DOUBLE_EQ(c.predicted, predict(c.level));
    if (c.level < kMaxQualityLevel) EXPECT_GT(predict(c.level + 1), budget);
}

INSTANTIATE_TEST_SUITE_P(Budgets, QualityBudget, ::testing::Values(20.0, 60.0, 250.0, 1000.0),
                         [](const ::testing::TestParamInfo<double>& i) {
                             return std::to_string(int(i.param)) + "ms";
                         });

// Below the cheapest level's time: the cheapest, marked as a fall-back.
TEST(QualityBudgetTiny, FallsBackToTheCheapest) {
    const TimeModel m{4.0, 1.5e-6, 3e-5};
    const LevelChoice c = chooseLevelForBudget([&](int level) { return m.predict(workOf(level)); }, 1.0);
    EXPECT_TRUE(c.fellBack);
    EXPECT_EQ(c.level, kMinQualityLevel);
}

// ---- the error chooser on a lens ---------------------------------------------------------------------

class QualityLens : public RenderTest {
protected:
    static Scene lens() {
        Scene s = loadScene(std::string(CAUSTICA_SOURCE_DIR) + "/samples/ball-lens.scene");
        applyOverride(s, "width=96");
        applyOverride(s, "height=72");
        return s;
    }
    // Far finer than any level the targets below choose: the converged sweep, for the measure.
    static const ImageRGBA& converged() {
        static ImageRGBA image = [] {
            Scene s = lens();
            applyQualitySetting(s, qualityLevel(13));
            return renderer().render(s).image;
        }();
        return image;
    }
};

// Two targets: each result's error against the much finer sweep is within 25 % of its target or
// below it, and the smaller target is not met more cheaply than the larger.
TEST_F(QualityLens, ErrorTargetIsMetAndASmallerOneCostsNoLess) {
    const Scene scene = lens();
    int previousLevel = -1;
    for (double target : {0.03, 0.015}) {
        const QualityChoice c = chooseQuality(renderer(), scene, {.error = target});
        EXPECT_EQ(c.calibrationRenders, 3);
        EXPECT_GT(c.convergence.order, 0.0);
        EXPECT_TRUE(c.warnings.empty()) << c.warnings.front();
        EXPECT_LE(c.predictedError, target);
        ASSERT_TRUE(c.result);
        EXPECT_EQ(c.result->planes, c.setting.slices);
        const ImageRGBA& result = c.result->image;
        const double measured = renderDifference(result, converged());
        EXPECT_LE(measured, 1.25 * target) << "target " << target << ", " << describeQualityChoice(c);
        EXPECT_GE(c.setting.level, previousLevel) << describeQualityChoice(c);
        previousLevel = c.setting.level;
        RecordProperty("choice_" + std::to_string(target), describeQualityChoice(c) + fmt::format(", measured {:.4f}", measured));
    }
    // The calibration alone does not meet the smaller target: the choice is no shortcut.
    EXPECT_GT(renderDifference([&] {
                  Scene s = scene;
                  applyQualitySetting(s, qualityLevel(kErrorCalibrationLevels[0]));
                  return renderer().render(s).image;
              }(),
                               converged()),
              1.25 * 0.015);
}

// A receiver sphere and a light: the smallest valid scene.
const char* kScene = "light { direction 0 -1 -1 irradiance 1 1 1 }\n"
                     "material m { }\n"
                     "object o { material m sphere { center 0 0 0 radius 1 } }\n";

// ---- the viewer ------------------------------------------------------------------------------------

class QualityViewer : public VulkanTest {
protected:
    view::ViewSession session(double budgetMs) {
        Scene scene = loadScene(std::string(CAUSTICA_SOURCE_DIR) + "/samples/ball-lens.scene");
        applyOverride(scene, "quality=auto");
        applyOverride(scene, "error=0.03");
        if (budgetMs > 0.0) applyOverride(scene, fmt::format("budget={}", budgetMs));
        view::ViewState state(scene);
        view::ViewSettings vs = state.settings();
        vs.resolutionScale = 1.0;
        state.apply(view::SetViewSettings{vs});
        view::ViewSession s(context(), std::move(state));
        s.setViewport(64, 48);
        return s;
    }
};

// Still: the error calibration's levels one frame each, then the level they chose (or the last
// calibration, already finer), then nothing more to do.
TEST_F(QualityViewer, StillFramesRefineThroughTheCalibrationToTheTarget) {
    view::ViewSession s = session(0.0);
    for (int level : kErrorCalibrationLevels) {
        ASSERT_TRUE(s.frame());
        ASSERT_TRUE(s.renderError().empty()) << s.renderError();
        EXPECT_EQ(s.quality().level, level) << s.quality().status;
        EXPECT_EQ(s.lastResult().planes, qualityLevel(level).slices);
    }
    if (s.quality().mode != view::FrameMode::Refined) {
        ASSERT_TRUE(s.frame());
        EXPECT_GT(s.quality().level, kErrorCalibrationLevels[2]);
    }
    EXPECT_EQ(s.quality().mode, view::FrameMode::Refined);
    EXPECT_GE(s.quality().predictedError, 0.0);
    EXPECT_LE(s.quality().predictedError, 0.03) << s.quality().status;
    EXPECT_NE(s.quality().status.find("predicted error"), std::string::npos) << s.quality().status;
    EXPECT_FALSE(s.frame());
}

// Moving: the level whose modelled time fits the frame budget (here three times the first frame's
// time: the model from that one frame is linear in the slices); a budget nothing fits gets the cheapest.
TEST_F(QualityViewer, MovingFramesKeepTheBudget) {
    view::ViewSession s = session(0.0);
    s.setMoving(true);
    s.apply(view::Orbit{0.05, 0.0});
    ASSERT_TRUE(s.frame());
    ASSERT_TRUE(s.renderError().empty()) << s.renderError();
    EXPECT_EQ(s.quality().mode, view::FrameMode::Moving);
    EXPECT_EQ(s.quality().level, kBudgetCalibrationLevels[0]);  // nothing measured yet
    const double firstMs = s.lastResult().gpuTimeAvailable() ? s.lastResult().gpuMs : s.lastResult().wallMs;
    view::ViewSettings vs = s.state().settings();
    vs.targetFps = 1000.0 / (3.0 * firstMs);
    s.apply(view::SetViewSettings{vs});
    s.apply(view::Orbit{0.05, 0.0});
    ASSERT_TRUE(s.frame());
    EXPECT_EQ(s.quality().mode, view::FrameMode::Moving);
    const int level = s.quality().level;
    EXPECT_LE(double(qualityLevel(level).slices), 3.0 * qualityLevel(kBudgetCalibrationLevels[0]).slices)
        << s.quality().status;
    EXPECT_GT(double(qualityLevel(level + 1).slices), 3.0 * qualityLevel(kBudgetCalibrationLevels[0]).slices)
        << s.quality().status;
    EXPECT_NE(s.quality().status.find("quality auto"), std::string::npos) << s.quality().status;

    view::ViewSession tight = session(1e-6);
    tight.setMoving(true);
    for (int i = 0; i < 2; ++i) {
        tight.apply(view::Orbit{0.05, 0.0});
        ASSERT_TRUE(tight.frame());
    }
    EXPECT_EQ(tight.quality().level, kMinQualityLevel) << tight.quality().status;
}

// The panel's switch: quality auto and its target, checked, and saved into the scene as keys.
TEST(QualityViewerEdit, SwitchesQualityAutoAndSavesIt) {
    SyntaxTree source;
    LoadResult loaded = parseSceneText(std::string("render { slices 8 }\n") + kScene, "q.scene", {}, &source);
    ASSERT_TRUE(loaded.ok());
    view::ViewState state(*loaded.scene);
    state.setSource(source);
    EXPECT_THROW(state.apply(view::SetQuality{true, 2.0}), std::invalid_argument);
    EXPECT_FALSE(state.scene().render.autoQuality);
    state.apply(view::SetQuality{true, 0.01});
    EXPECT_TRUE(state.scene().render.autoQuality);
    LoadResult saved = parseSceneText(state.sceneText(), "saved.scene");
    ASSERT_TRUE(saved.ok());
    EXPECT_TRUE(saved.scene->render.autoQuality);
    EXPECT_EQ(saved.scene->render.targetError, 0.01);
    state.apply(view::SetQuality{false, 0.01});
    EXPECT_FALSE(parseSceneText(state.sceneText(), "saved.scene").scene->render.autoQuality);
}

// ---- the scene language and the command line ------------------------------------------------------

LoadResult parse(const std::string& render) { return parseSceneText(render + "\n" + kScene, "q.scene"); }

std::string firstError(const LoadResult& r) {
    for (auto& d : r.diagnostics)
        if (d.isError()) return d.str();
    return "";
}

TEST(QualityScene, QualityAutoParsesWithItsTargets) {
    LoadResult r = parse("render { quality auto  error 0.05  budget 40 }");
    ASSERT_TRUE(r.ok()) << firstError(r);
    EXPECT_TRUE(r.scene->render.autoQuality);
    EXPECT_EQ(r.scene->render.targetError, 0.05);
    EXPECT_EQ(r.scene->render.budgetMs, 40.0);
    LoadResult fixed = parse("render { quality fixed }");
    ASSERT_TRUE(fixed.ok());
    EXPECT_FALSE(fixed.scene->render.autoQuality);
    EXPECT_FALSE(parse("render { }").scene->render.autoQuality);
    // A target without quality auto does nothing, and is told so.
    LoadResult unused = parse("render { error 0.05 }");
    ASSERT_TRUE(unused.ok());
    ASSERT_EQ(unused.diagnostics.size(), 1u);
    EXPECT_EQ(unused.diagnostics[0].str(), "q.scene:1:10: warning: 'error' has no effect without 'quality auto'");
    // --set as for every render key.
    Scene s = *parse("").scene;
    applyOverride(s, "quality=auto");
    applyOverride(s, "budget=16");
    EXPECT_TRUE(s.render.autoQuality);
    EXPECT_EQ(s.render.budgetMs, 16.0);
    EXPECT_THROW(applyOverride(s, "quality=best"), std::invalid_argument);
}

struct BadValue {
    const char* render;
    const char* message;
};

void PrintTo(const BadValue& b, std::ostream* out) { *out << b.render; }

class QualitySceneErrors : public ::testing::TestWithParam<BadValue> {};

TEST_P(QualitySceneErrors, LocatedAtTheValue) {
    const LoadResult r = parse(GetParam().render);
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(firstError(r), GetParam().message);
}

INSTANTIATE_TEST_SUITE_P(
    Values, QualitySceneErrors,
    ::testing::Values(
        BadValue{"render { quality best }", "q.scene:1:18: error: 'quality' must be auto or fixed, got 'best'"},
        BadValue{"render { quality autoo }",
                 "q.scene:1:18: error: 'quality' must be auto or fixed, got 'autoo'; did you mean 'auto'?"},
        BadValue{"render { quality 1 }", "q.scene:1:10: error: 'quality' takes one name"},
        BadValue{"render { quality auto error 0 }", "q.scene:1:29: error: 'error' must be in (0, 1], got 0"},
        BadValue{"render { quality auto error 1.5 }", "q.scene:1:29: error: 'error' must be in (0, 1], got 1.5"},
        BadValue{"render { quality auto budget -3 }", "q.scene:1:30: error: 'budget' must be in (0, 1000000], got -3"},
        BadValue{"render { quality auto budget fast }",
                 "q.scene:1:23: error: 'budget' takes 1 number, got 0"}),
    [](const ::testing::TestParamInfo<BadValue>& i) { return "case" + std::to_string(i.index); });

fs::path tinyScene() {
    const fs::path path = processScratchDir("caustica-quality") / "tiny.scene";
    std::ofstream(path) << "render { width 8 height 6 slices 2 }\n" << kScene;
    return path;
}

std::string renderCommand(const std::string& options) {
    const fs::path scene = tinyScene();
    return "render '" + scene.string() + "' -o '" + (scene.parent_path() / "out.exr").string() + "' " + options;
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

struct BadOption {
    const char* options;
    const char* message;
};

void PrintTo(const BadOption& b, std::ostream* out) { *out << b.options; }

class QualityCliErrors : public ::testing::TestWithParam<BadOption> {};

// Refused before anything renders, named as typed, exit 2.
TEST_P(QualityCliErrors, BadNumbersAreRefusedByName) {
    const RunResult r = runCaustica(renderCommand(GetParam().options));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_TRUE(contains(r.output, GetParam().message)) << r.output;
    EXPECT_FALSE(contains(r.output, "quality auto:")) << r.output;
}

INSTANTIATE_TEST_SUITE_P(
    Options, QualityCliErrors,
    ::testing::Values(BadOption{"--error 0", "--error 0: error: 'error' must be in (0, 1], got 0\n"},
                      BadOption{"--error 2", "--error 2: error: 'error' must be in (0, 1], got 2\n"},
                      BadOption{"--error abc", "--error abc: error: 'error' takes numbers, got the name 'abc'\n"},
                      BadOption{"--budget 0", "--budget 0: error: 'budget' must be in (0, 1000000], got 0\n"},
                      BadOption{"--budget 1e9", "--budget 1e9: error: 'budget' must be in (0, 1000000], got 1e9\n"},
                      BadOption{"--quality best", "--quality best: error: 'quality' must be auto or fixed, got 'best'\n"},
                      BadOption{"--quality fixed --error 0.1",
                                "caustica render: error: --quality fixed with --error: a target error or a budget "
                                "needs --quality auto\n"}),
    [](const ::testing::TestParamInfo<BadOption>& i) { return "case" + std::to_string(i.index); });

// --error renders what it chose and says so in one line.
TEST(QualityCli, ErrorPrintsTheChoice) {
    const RunResult r = runCaustica(renderCommand("--error 0.5"));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "quality auto: ")) << r.output;
    EXPECT_TRUE(contains(r.output, "predicted error")) << r.output;
    EXPECT_TRUE(contains(r.output, "calibration 3 renders")) << r.output;
}

// A budget no setting fits: the cheapest, with a warning that says so.
TEST(QualityCli, TinyBudgetFallsBackWithAWarning) {
    const RunResult r = runCaustica(renderCommand("--budget 0.000001"));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "warning: the budget 1e-06 ms is below the cheapest setting's")) << r.output;
    EXPECT_TRUE(contains(r.output, "rendering the cheapest (16 slices)")) << r.output;
    EXPECT_TRUE(contains(r.output, "quality auto: 16 slices")) << r.output;
}

// Both: the budget has the last word where the error would need more (the ball lens, whose error at
// the cheapest level is far above the target).
TEST(QualityCli, BudgetWinsOverAnErrorThatNeedsMore) {
    const fs::path out = tinyScene().parent_path() / "lens.exr";
    const RunResult r = runCaustica("render '" + std::string(CAUSTICA_SOURCE_DIR) + "/samples/ball-lens.scene' -o '" +
                                    out.string() + "' --width 32 --height 24 --error 0.001 --budget 0.000001");
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "quality auto: 16 slices")) << r.output;
    EXPECT_TRUE(contains(r.output, "which limited the error")) << r.output;
}

}  // namespace
}  // namespace caustica::test
