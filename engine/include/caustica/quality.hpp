// Automatic quality: the sweep's slices, light grid (light_scale) and light filter chosen for a
// target error, or for the best error that fits a frame time (docs/quality.md).
//
//   QualityChoice q = chooseQuality(renderer, scene, {.error = 0.02});
//   applyQualitySetting(scene, q.setting);          // q.result holds its render
//
// The settings form one ladder of levels, each a factor sqrt(2) more slices and sqrt(sqrt(2)) more
// light texels along each side than the one before. The error is the mean relative error
// (compareImages' meanRelError, `caustica compare`'s and report.csv's mean_rel_error) of a render
// against the converged sweep, the limit of the ladder. It is estimated without that limit from
// calibration renders two levels apart (a refinement of 2 in slices): their differences fall as
// C r^-p with the refinement r, so the order p and C follow from them (Richardson), and the error of
// a render at r is C r^-p / (1 - 2^-p). The time is modelled as linear in pixel-planes and light
// texel-planes, fitted to the calibration renders' GPU times.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <caustica/dsl/scene.hpp>
#include <caustica/image.hpp>
#include <caustica/renderer.hpp>

namespace caustica {

// One rung of the ladder.
struct QualitySetting {
    int level = 0;
    int slices = 16;
    double lightScale = 1.0;
    double filter = 1.0;
};

inline constexpr int kMinQualityLevel = 0;    // 16 slices, light_scale 0.35
inline constexpr int kMaxQualityLevel = 18;   // 8192 slices (kMaxSlices), light_scale 4 (kMaxLightScale)
// The levels the chooser calibrates at (64, 128 and 256 slices), for an error and for a budget
// (three times: a model with a constant term).
inline constexpr int kErrorCalibrationLevels[] = {4, 6, 8};
inline constexpr int kBudgetCalibrationLevels[] = {4, 6, 8};

// Level `level` (clamped to the ladder): slices 16 x 2^(level/2), light_scale 2^(level/4 - 1.5) up
// to 4, filter max(1, light_scale) light texels, so that the filter spans at least one image pixel.
QualitySetting qualityLevel(int level);
// The level's refinement relative to level 0: 2^(level/2) (its slices over 16, before rounding).
double qualityRefinement(int level);
// Writes the setting's slices, light_scale and filter into the scene's render settings.
void applyQualitySetting(Scene& scene, const QualitySetting& setting);

// ---- the error -----------------------------------------------------------------------------------

// The measure of the error: the mean relative error of `coarse` against `fine` (compareImages).
double renderDifference(const ImageRGBA& coarse, const ImageRGBA& fine);

// Differences d_i = |I(r_i) - I(r_i ratio)| modelled as d = coefficient r^-order.
struct ConvergenceEstimate {
    double order = 0.0;        // p
    double coefficient = 0.0;  // C
    double ratio = 2.0;        // refinement between the renders each difference compares
    bool measured = false;     // false: the differences did not fall, and `order` is assumed
    // Estimated error of a render at refinement r against the converged answer: C r^-p / (1 - ratio^-p).
    double errorAt(double refinement) const;
};

// Orders below this are not trusted: the chooser assumes kAssumedOrder instead (and says so).
inline constexpr double kMinTrustedOrder = 0.2;
inline constexpr double kAssumedOrder = 0.5;
inline constexpr double kMaxOrder = 4.0;

// Least-squares fit of log d against log r. `refinements` are the coarser renders' r of each
// difference, in increasing order. Throws std::invalid_argument when the lists differ in length or
// hold fewer than two differences, a refinement that is not positive, or a difference that is
// negative or not finite. When the fitted order is below kMinTrustedOrder (the differences do not
// fall), `measured` is false, the order is kAssumedOrder and the coefficient is taken from the finest
// difference; when every difference is 0 the coefficient is 0 (converged). Orders above kMaxOrder are
// clamped to it.
ConvergenceEstimate fitConvergence(const std::vector<double>& refinements, const std::vector<double>& differences,
                                   double ratio);
// The same from renders at increasing refinements in a constant ratio (at least three).
ConvergenceEstimate estimateConvergence(const std::vector<ImageRGBA>& renders, const std::vector<double>& refinements);

// ---- the time ------------------------------------------------------------------------------------

// What a sweep does: pixels x planes swept, and light texels x planes swept (summed over lights).
struct SweepWork {
    double pixelPlanes = 0.0;
    double lightTexelPlanes = 0.0;
};

struct TimeSample {
    SweepWork work;
    double ms = 0.0;
};

// ms = constantMs + msPerPixelPlane x pixelPlanes + msPerLightTexelPlane x lightTexelPlanes, every
// coefficient at least 0.
struct TimeModel {
    double constantMs = 0.0;
    double msPerPixelPlane = 0.0;
    double msPerLightTexelPlane = 0.0;
    double predict(const SweepWork& work) const;
};

// Non-negative least squares over the samples: of the subsets of {pixel-planes, light
// texel-planes, constant} with no more terms than samples, the one with the least residual whose
// coefficients are all non-negative (ties go to the fuller model). Throws std::invalid_argument for
// no samples or a time that is negative or not finite.
TimeModel fitTimeModel(const std::vector<TimeSample>& samples);

// The work a render did (RenderResult's planes swept and light texels swept).
SweepWork measuredWork(const RenderResult& result, int width, int height);
// The work of `setting`, scaled from the work measured at `measuredAt`: pixel-planes with the slices,
// light texel-planes with the slices and light_scale squared.
SweepWork predictedWork(const QualitySetting& setting, const SweepWork& measured, const QualitySetting& measuredAt);

// ---- the choice ----------------------------------------------------------------------------------

struct LevelChoice {
    int level = kMinQualityLevel;
    double predicted = 0.0;   // error or milliseconds at `level`
    bool fellBack = false;    // no level meets the target: the finest (error) or the cheapest (budget)
};

// The cheapest level in [minLevel, maxLevel] whose estimated error is at most `targetError`.
LevelChoice chooseLevelForError(const ConvergenceEstimate& estimate, double targetError,
                                int minLevel = kMinQualityLevel, int maxLevel = kMaxQualityLevel);
// The finest level in [minLevel, maxLevel] whose predicted time is at most `budgetMs` (the time
// grows with the level); the next level up exceeds it or is past maxLevel.
LevelChoice chooseLevelForBudget(const std::function<double(int level)>& predictMs, double budgetMs,
                                 int minLevel = kMinQualityLevel, int maxLevel = kMaxQualityLevel);

// What to reach: a target error, a frame time, or both (then the error's choice, unless it needs more
// than the budget: the budget wins). Neither (both 0): the error kDefaultTargetError.
struct QualityTarget {
    double error = 0.0;
    double budgetMs = 0.0;
};

struct QualityChoice {
    QualitySetting setting;
    double predictedError = -1.0;  // estimated at `setting` (the budget's calibration gives it too)
    double predictedMs = -1.0;     // < 0: not modelled (an error alone)
    double targetError = 0.0, budgetMs = 0.0;
    ConvergenceEstimate convergence;
    TimeModel timeModel;
    bool budgetLimited = false;     // the target error needed more than the budget allows
    bool adjusted = false;          // the check's time moved the choice (lower: it exceeded the budget; higher: room left)
    bool timesAreWall = false;      // no GPU timestamps: the model was fitted to wall times
    int calibrationRenders = 0;     // renders the choice made (the check of a budget included)
    double calibrationGpuMs = 0.0;  // their GPU time (wall time when there are no timestamps)
    double calibrationWallMs = 0.0;
    std::vector<std::string> warnings;      // a target that cannot be met, an order that was assumed
    std::optional<RenderResult> result;     // the render at `setting` (always made; a calibration's where it is one)
};

// Renders the calibration levels of `scene` (its image size, lights and everything else as given;
// slices, light_scale and filter from the ladder), estimates and chooses. With a budget it first
// renders the cheapest level untimed (pipelines compile, caches fill), then renders the chosen level
// to check it: its time joins the model, which chooses once more (a lower level when the check
// exceeded the budget, a higher one where the model now says it fits), and that level is rendered. `options` are used for every render (its progress is
// called for each). Renders the chosen level too (`result`): where that level does not fit the device
// (ResourceError) it steps down a level at a time, with a warning. Throws what Renderer::render
// throws for the calibration, and std::invalid_argument for a target that is negative or not finite.
QualityChoice chooseQuality(Renderer& renderer, const Scene& scene, const QualityTarget& target,
                            const RenderOptions& options = {});

// One line: "quality auto: 181 slices, light_scale 1.19, filter 1.19 (level 7); predicted error
// 0.0195 (target 0.02, order 0.63); calibration 3 renders, 410 ms GPU".
std::string describeQualityChoice(const QualityChoice& choice);

}  // namespace caustica
