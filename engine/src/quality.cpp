#include "caustica/quality.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <span>
#include <stdexcept>

#include <fmt/format.h>

#include "caustica/metrics.hpp"

namespace caustica {

QualitySetting qualityLevel(int level) {
    QualitySetting s;
    s.level = std::clamp(level, kMinQualityLevel, kMaxQualityLevel);
    s.slices = std::clamp(int(std::lround(16.0 * qualityRefinement(s.level))), 1, kMaxSlices);
    s.lightScale = std::min(kMaxLightScale, std::exp2(s.level / 4.0 - 1.5));
    s.filter = std::clamp(s.lightScale, 1.0, kMaxFilter);
    return s;
}

double qualityRefinement(int level) { return std::exp2(level / 2.0); }

void applyQualitySetting(Scene& scene, const QualitySetting& setting) {
    scene.render.slices = setting.slices;
    scene.render.lightScale = setting.lightScale;
    scene.render.filter = setting.filter;
}

// ---- the error -----------------------------------------------------------------------------------

double renderDifference(const ImageRGBA& coarse, const ImageRGBA& fine) {
    return compareImages(coarse, fine).meanRelError;
}

double ConvergenceEstimate::errorAt(double refinement) const {
    if (!(coefficient > 0.0)) return 0.0;
    return coefficient * std::pow(refinement, -order) / (1.0 - std::pow(ratio, -order));
}

ConvergenceEstimate fitConvergence(const std::vector<double>& refinements, const std::vector<double>& differences,
                                   double ratio) {
    if (refinements.size() != differences.size())
        throw std::invalid_argument("fitConvergence: as many refinements as differences are needed");
    if (differences.size() < 2) throw std::invalid_argument("fitConvergence: at least two differences are needed");
    if (!(ratio > 1.0) || !std::isfinite(ratio))
        throw std::invalid_argument(fmt::format("fitConvergence: the ratio must be above 1, got {}", ratio));
    for (std::size_t i = 0; i < differences.size(); ++i) {
        if (!(refinements[i] > 0.0) || !std::isfinite(refinements[i]))
            throw std::invalid_argument(fmt::format("fitConvergence: refinement {} is not positive", refinements[i]));
        if (!(differences[i] >= 0.0) || !std::isfinite(differences[i]))
            throw std::invalid_argument(fmt::format("fitConvergence: difference {} is not a finite number >= 0", differences[i]));
    }
    ConvergenceEstimate e;
    e.ratio = ratio;
    const double finestR = refinements.back(), finestD = differences.back();
    if (std::all_of(differences.begin(), differences.end(), [](double d) { return d == 0.0; })) {
        e.order = kMaxOrder;
        e.coefficient = 0.0;
        e.measured = true;
        return e;
    }
    // A zero difference before a later non-zero one has no logarithm: the sequence does not fall.
    bool positive = std::all_of(differences.begin(), differences.end(), [](double d) { return d > 0.0; });
    double order = 0.0;
    double logC = 0.0;
    if (positive) {
        const double n = double(differences.size());
        double sx = 0, sy = 0, sxx = 0, sxy = 0;
        for (std::size_t i = 0; i < differences.size(); ++i) {
            const double x = std::log(refinements[i]), y = std::log(differences[i]);
            sx += x, sy += y, sxx += x * x, sxy += x * y;
        }
        const double det = n * sxx - sx * sx;
        if (det > 0.0) {
            const double slope = (n * sxy - sx * sy) / det;
            order = -slope;
            logC = (sy - slope * sx) / n;
        }
    } else if (finestD == 0.0) {
        // The last difference is 0 but not every one: converged from there on.
        e.order = kMaxOrder;
        e.coefficient = 0.0;
        e.measured = true;
        return e;
    }
    if (positive && std::isfinite(order) && order >= kMinTrustedOrder) {
        e.measured = true;
        e.order = std::min(order, kMaxOrder);
        e.coefficient = order <= kMaxOrder ? std::exp(logC) : finestD * std::pow(finestR, e.order);
    } else {
        e.measured = false;
        e.order = kAssumedOrder;
        e.coefficient = finestD * std::pow(finestR, e.order);
    }
    return e;
}

ConvergenceEstimate estimateConvergence(const std::vector<ImageRGBA>& renders, const std::vector<double>& refinements) {
    if (renders.size() != refinements.size() || renders.size() < 3)
        throw std::invalid_argument("estimateConvergence: at least three renders, each with its refinement, are needed");
    const double ratio = refinements[1] / refinements[0];
    for (std::size_t i = 1; i < refinements.size(); ++i)
        if (!(std::abs(refinements[i] / refinements[i - 1] / ratio - 1.0) < 1e-6) || !(ratio > 1.0))
            throw std::invalid_argument("estimateConvergence: the refinements must grow in a constant ratio above 1");
    std::vector<double> r, d;
    for (std::size_t i = 0; i + 1 < renders.size(); ++i) {
        r.push_back(refinements[i]);
        d.push_back(renderDifference(renders[i], renders[i + 1]));
    }
    return fitConvergence(r, d, ratio);
}

// ---- the time ------------------------------------------------------------------------------------

double TimeModel::predict(const SweepWork& work) const {
    return constantMs + msPerPixelPlane * work.pixelPlanes + msPerLightTexelPlane * work.lightTexelPlanes;
}

namespace {

// Solves the normal equations of the least-squares fit with the terms in `use` (bit 0 pixel-planes,
// bit 1 light texel-planes, bit 2 constant); false when they are singular.
bool solveSubset(const std::vector<TimeSample>& samples, unsigned use, double coef[3]) {
    int terms[3], n = 0;
    for (int t = 0; t < 3; ++t)
        if (use & (1u << t)) terms[n++] = t;
    auto feature = [](const TimeSample& s, int t) {
        return t == 0 ? s.work.pixelPlanes : t == 1 ? s.work.lightTexelPlanes : 1.0;
    };
    // Columns scaled to their largest magnitude, so that pixel counts of 1e9 and a constant of 1 mix.
    double scale[3] = {1, 1, 1};
    for (int j = 0; j < n; ++j) {
        double m = 0.0;
        for (auto& s : samples) m = std::max(m, std::abs(feature(s, terms[j])));
        if (!(m > 0.0)) return false;
        scale[j] = m;
    }
    double a[3][4] = {};
    for (auto& s : samples)
        for (int i = 0; i < n; ++i) {
            const double fi = feature(s, terms[i]) / scale[i];
            for (int j = 0; j < n; ++j) a[i][j] += fi * feature(s, terms[j]) / scale[j];
            a[i][3] += fi * s.ms;
        }
    for (int c = 0; c < n; ++c) {  // Gauss-Jordan with partial pivoting
        int p = c;
        for (int r = c + 1; r < n; ++r)
            if (std::abs(a[r][c]) > std::abs(a[p][c])) p = r;
        if (!(std::abs(a[p][c]) > 1e-12)) return false;
        std::swap(a[p], a[c]);
        for (int r = 0; r < n; ++r) {
            if (r == c) continue;
            const double f = a[r][c] / a[c][c];
            for (int k = c; k < 4; ++k) a[r][k] -= f * a[c][k];
        }
    }
    coef[0] = coef[1] = coef[2] = 0.0;
    for (int j = 0; j < n; ++j) coef[terms[j]] = a[j][3] / a[j][j] / scale[j];
    return true;
}

}  // namespace

TimeModel fitTimeModel(const std::vector<TimeSample>& samples) {
    if (samples.empty()) throw std::invalid_argument("fitTimeModel: no samples");
    for (auto& s : samples)
        if (!(s.ms >= 0.0) || !std::isfinite(s.ms))
            throw std::invalid_argument(fmt::format("fitTimeModel: time {} ms is not a finite number >= 0", s.ms));
    // The fuller models first, so that an exact fit with more terms wins a tie.
    static constexpr unsigned kSubsets[] = {0b111, 0b011, 0b101, 0b110, 0b001, 0b010, 0b100};
    double best = std::numeric_limits<double>::infinity();
    TimeModel model;
    bool found = false;
    double total = 0.0;
    for (auto& s : samples) total += s.ms * s.ms;
    for (unsigned use : kSubsets) {
        const int terms = std::popcount(use);
        if (terms > int(samples.size())) continue;
        double c[3];
        if (!solveSubset(samples, use, c)) continue;
        if (c[0] < 0.0 || c[1] < 0.0 || c[2] < 0.0) continue;
        double residual = 0.0;
        for (auto& s : samples) {
            const double e = c[2] + c[0] * s.work.pixelPlanes + c[1] * s.work.lightTexelPlanes - s.ms;
            residual += e * e;
        }
        if (residual < best - 1e-12 * (total + 1.0)) {
            best = residual;
            model = {c[2], c[0], c[1]};
            found = true;
        }
    }
    if (!found) {  // only a constant is left: the mean
        double sum = 0.0;
        for (auto& s : samples) sum += s.ms;
        model = {sum / double(samples.size()), 0.0, 0.0};
    }
    return model;
}

SweepWork measuredWork(const RenderResult& result, int width, int height) {
    SweepWork w;
    const int planes = std::max(0, result.lastPlane - result.firstPlane + 1);
    w.pixelPlanes = double(width) * double(height) * double(planes);
    w.lightTexelPlanes = double(result.lightTexelsSwept);
    return w;
}

SweepWork predictedWork(const QualitySetting& setting, const SweepWork& measured, const QualitySetting& measuredAt) {
    const double slices = double(setting.slices) / double(measuredAt.slices);
    const double texels = (setting.lightScale / measuredAt.lightScale) * (setting.lightScale / measuredAt.lightScale);
    return {measured.pixelPlanes * slices, measured.lightTexelPlanes * slices * texels};
}

// ---- the choice ----------------------------------------------------------------------------------

LevelChoice chooseLevelForError(const ConvergenceEstimate& estimate, double targetError, int minLevel, int maxLevel) {
    LevelChoice c;
    for (int level = minLevel; level <= maxLevel; ++level) {
        c.level = level;
        c.predicted = estimate.errorAt(qualityRefinement(level));
        if (c.predicted <= targetError) return c;
    }
    c.fellBack = true;
    return c;
}

LevelChoice chooseLevelForBudget(const std::function<double(int level)>& predictMs, double budgetMs, int minLevel,
                                 int maxLevel) {
    LevelChoice c;
    c.level = minLevel;
    c.predicted = predictMs(minLevel);
    if (!(c.predicted <= budgetMs)) {
        c.fellBack = true;
        return c;
    }
    for (int level = minLevel + 1; level <= maxLevel; ++level) {
        const double ms = predictMs(level);
        if (!(ms <= budgetMs)) break;
        c.level = level;
        c.predicted = ms;
    }
    return c;
}

namespace {

struct Calibration {
    QualitySetting setting;
    RenderResult result;
    double ms = 0.0;     // GPU time, or wall time without timestamps
    bool timed = true;   // false: the warm-up, whose time is not the level's
};

}  // namespace

QualityChoice chooseQuality(Renderer& renderer, const Scene& scene, const QualityTarget& target,
                            const RenderOptions& options) {
    if (!(target.error >= 0.0) || !std::isfinite(target.error))
        throw std::invalid_argument(fmt::format("chooseQuality: the target error must be a finite number >= 0, got {}", target.error));
    if (!(target.budgetMs >= 0.0) || !std::isfinite(target.budgetMs))
        throw std::invalid_argument(fmt::format("chooseQuality: the budget must be a finite number >= 0, got {}", target.budgetMs));
    QualityChoice choice;
    const bool byBudget = target.budgetMs > 0.0;
    const bool byError = target.error > 0.0 || !byBudget;
    choice.targetError = byError ? (target.error > 0.0 ? target.error : kDefaultTargetError) : 0.0;
    choice.budgetMs = target.budgetMs;
    const int width = scene.render.width, height = scene.render.height;

    std::vector<Calibration> calibrations;
    // The timed render of `level`, made where there is none yet.
    auto renderAt = [&](int level, bool timed = true) -> const Calibration& {
        for (auto& c : calibrations)
            if (c.setting.level == level && c.timed) return c;
        Scene s = scene;
        Calibration c;
        c.setting = qualityLevel(level);
        c.timed = timed;
        applyQualitySetting(s, c.setting);
        c.result = renderer.render(s, options);
        if (!c.result.gpuTimeAvailable()) choice.timesAreWall = true;
        c.ms = c.result.gpuTimeAvailable() ? c.result.gpuMs : c.result.wallMs;
        ++choice.calibrationRenders;
        choice.calibrationGpuMs += c.ms;
        choice.calibrationWallMs += c.result.wallMs;
        calibrations.push_back(std::move(c));
        return calibrations.back();
    };
    // The first render compiles pipelines and fills caches (on some drivers inside the timed
    // dispatches): with a budget, the cheapest level first, untimed, so that the model sees warm times.
    if (byBudget) renderAt(kMinQualityLevel, false);
    for (int level : byError ? std::span<const int>(kErrorCalibrationLevels) : std::span<const int>(kBudgetCalibrationLevels))
        renderAt(level);

    // The error's estimate, also for a budget (its calibration is the same): the error it leads to.
    std::vector<ImageRGBA> images;
    std::vector<double> refinements;
    for (auto& c : calibrations) {
        if (!c.timed) continue;
        images.push_back(c.result.image);
        refinements.push_back(qualityRefinement(c.setting.level));
    }
    choice.convergence = estimateConvergence(images, refinements);
    if (!choice.convergence.measured)
        choice.warnings.push_back(fmt::format(
            "the calibration renders' differences do not fall with the slices: order {} assumed, the estimate is rough",
            kAssumedOrder));
    int errorLevel = kMaxQualityLevel;
    if (byError) {
        const LevelChoice e = chooseLevelForError(choice.convergence, choice.targetError);
        errorLevel = e.level;
        choice.predictedError = e.predicted;
        if (e.fellBack)
            choice.warnings.push_back(fmt::format("the target error {} is out of reach: the finest setting ({} slices) is "
                                                  "predicted at {:.3g}",
                                                  choice.targetError, qualityLevel(e.level).slices, e.predicted));
    }

    int level = errorLevel;
    if (byBudget) {
        std::vector<TimeSample> samples;
        for (auto& c : calibrations)
            if (c.timed) samples.push_back({measuredWork(c.result, width, height), c.ms});
        // Other levels' work scaled from the finest calibration's (copied: renderAt grows the list).
        const QualitySetting finestSetting = calibrations.back().setting;
        const SweepWork finestWork = measuredWork(calibrations.back().result, width, height);
        auto predictor = [finestSetting, finestWork](const TimeModel& model) {
            return [=](int l) { return model.predict(predictedWork(qualityLevel(l), finestWork, finestSetting)); };
        };
        choice.timeModel = fitTimeModel(samples);
        LevelChoice b = chooseLevelForBudget(predictor(choice.timeModel), target.budgetMs, kMinQualityLevel,
                                             byError ? errorLevel : kMaxQualityLevel);
        level = b.level;
        choice.predictedMs = b.predicted;
        // Check: the chosen level's own time joins the model, and the level is chosen once more with
        // it: lower when the check exceeded the budget, higher where the model now says it fits.
        // (Not where no level fits: the cheapest it is.)
        const int checked = level;
        const bool fresh = std::none_of(calibrations.begin(), calibrations.end(),
                                        [&](const Calibration& c) { return c.setting.level == checked && c.timed; });
        if (fresh && !b.fellBack) {
            const Calibration& check = renderAt(level);
            const bool over = check.ms > target.budgetMs;
            samples.push_back({measuredWork(check.result, width, height), check.ms});
            choice.timeModel = fitTimeModel(samples);
            const int top = over ? level - 1 : (byError ? errorLevel : kMaxQualityLevel);
            if (top >= kMinQualityLevel) {
                const LevelChoice again = chooseLevelForBudget(predictor(choice.timeModel), target.budgetMs,
                                                               kMinQualityLevel, top);
                if (over || again.level > level) {
                    b = again;
                    level = b.level;
                    choice.predictedMs = b.predicted;
                    choice.adjusted = true;
                    renderAt(level);
                }
            }
        }
        choice.budgetLimited = byError && level < errorLevel;
        if (b.fellBack)
            choice.warnings.push_back(fmt::format("the budget {} ms is below the cheapest setting's {:.3g} ms: rendering "
                                                  "the cheapest ({} slices)",
                                                  target.budgetMs, b.predicted, qualityLevel(level).slices));
        choice.predictedError = choice.convergence.errorAt(qualityRefinement(level));
    }

    // The chosen level's render: the calibration's where it made one; a level above the
    // calibration that does not fit the device (its light grid, its planes) steps down until one does.
    choice.setting = qualityLevel(level);
    while (!choice.result) {
        for (auto& c : calibrations)
            if (c.setting.level == choice.setting.level) choice.result = c.result;
        if (choice.result) break;
        Scene s = scene;
        applyQualitySetting(s, choice.setting);
        try {
            choice.result = renderer.render(s, options);
        } catch (const ResourceError& e) {
            if (choice.setting.level <= kMinQualityLevel) throw;
            choice.warnings.push_back(fmt::format("{} slices at light_scale {:.3g} do not fit the device ({}): one level lower",
                                                  choice.setting.slices, choice.setting.lightScale, e.what()));
            choice.setting = qualityLevel(choice.setting.level - 1);
            choice.predictedError = choice.convergence.errorAt(qualityRefinement(choice.setting.level));
        }
    }
    return choice;
}

std::string describeQualityChoice(const QualityChoice& c) {
    std::string line = fmt::format("quality auto: {} slices, light_scale {:.3g}, filter {:.3g} (level {})", c.setting.slices,
                                   c.setting.lightScale, c.setting.filter, c.setting.level);
    if (c.predictedError >= 0.0)
        line += c.targetError > 0.0
                    ? fmt::format("; predicted error {:.3g} (target {:.3g}, order {:.2f}{})", c.predictedError,
                                  c.targetError, c.convergence.order, c.convergence.measured ? "" : " assumed")
                    : fmt::format("; predicted error {:.3g} (order {:.2f}{})", c.predictedError, c.convergence.order,
                                  c.convergence.measured ? "" : " assumed");
    if (c.predictedMs >= 0.0)
        line += fmt::format("; predicted {:.1f} ms {} (budget {:.4g} ms{}{})", c.predictedMs, c.timesAreWall ? "wall" : "GPU",
                            c.budgetMs, c.budgetLimited ? ", which limited the error" : "",
                            c.adjusted ? ", chosen again after the check" : "");
    line += fmt::format("; calibration {} render{}, {:.0f} ms {}", c.calibrationRenders,
                        c.calibrationRenders == 1 ? "" : "s", c.calibrationGpuMs, c.timesAreWall ? "wall" : "GPU");
    return line;
}

}  // namespace caustica
