#include "view_session.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include <fmt/format.h>

#include <caustica/dsl/parser.hpp>
#include <caustica/vk/context.hpp>

namespace caustica::view {

namespace {

std::string scaleText(double s) {
    // 0.5 -> "1/2", 0.25 -> "1/4", otherwise "x0.38"
    for (int d = 1; d <= 16; d *= 2)
        if (std::abs(s * d - 1.0) < 1e-6) return d == 1 ? "full" : fmt::format("1/{}", d);
    return fmt::format("x{:.2f}", s);
}

}  // namespace

std::string editedScenePath(const std::string& scenePath, const std::string& sceneName) {
    namespace fs = std::filesystem;
    const fs::path scene(scenePath);
    const fs::path dir = scenePath.empty() ? fs::path() : scene.parent_path();
    const std::string stem = scenePath.empty() ? (sceneName.empty() ? std::string("scene") : sceneName) : scene.stem().string();
    for (int n = 1;; ++n) {
        const fs::path candidate = dir / (n == 1 ? stem + "-edited.scene" : fmt::format("{}-edited-{}.scene", stem, n));
        std::error_code ec;
        if (!fs::exists(candidate, ec) && !ec) return candidate.string();
    }
}

ViewSession::ViewSession(vk::Context& context, ViewState state, std::string path)
    : context_(&context), renderer_(std::make_unique<Renderer>(context)), state_(std::move(state)), path_(std::move(path)) {
    if (!path_.empty()) {
        std::error_code ec;
        auto t = std::filesystem::last_write_time(path_, ec);
        if (!ec) stamp_ = t;
        size_ = std::filesystem::file_size(path_, ec);
    }
}

ViewSession::~ViewSession() = default;

void ViewSession::setViewport(int width, int height) {
    viewportWidth_ = std::max(1, width);
    viewportHeight_ = std::max(1, height);
}

// quality auto: moving (or still without refinement), the finest level whose time, modelled from
// the last frames, fits the frame budget; still, the error calibration's levels one frame each,
// then the level they choose for the target error.
FrameQuality ViewSession::chooseAuto() const {
    const ViewSettings& vs = state_.settings();
    const RenderSettings& r = state_.scene().render;
    const double budgetMs = r.budgetMs > 0.0 ? r.budgetMs : 1000.0 / vs.targetFps;
    FrameQuality q;
    const bool refining = !moving_ && vs.refine;
    q.mode = moving_ ? FrameMode::Moving : FrameMode::Still;
    q.scale = moving_ ? vs.resolutionScale * std::min(movingFactor_, vs.movingScale) : vs.resolutionScale;
    q.width = std::clamp(int(std::lround(viewportWidth_ * q.scale)), 1, kMaxImageSize);
    q.height = std::clamp(int(std::lround(viewportHeight_ * q.scale)), 1, kMaxImageSize);
    const int calibrations = int(std::size(kErrorCalibrationLevels));
    if (refining && int(autoCalibration_.size()) < calibrations) {
        q.mode = FrameMode::Refining;
        q.level = kErrorCalibrationLevels[autoCalibration_.size()];
    } else if (refining) {
        q.mode = FrameMode::Refined;
        q.level = std::max(autoChosen_, kErrorCalibrationLevels[calibrations - 1]);
        q.predictedError = autoPredictedError_;
    } else if (autoSamples_.empty()) {
        q.level = kBudgetCalibrationLevels[0];
    } else {
        // The latest frame's work, scaled to this size: pixels with the area, light texels with the
        // square of the longer side (the light grid follows it).
        const AutoSample& last = autoSamples_.back();
        const double area = double(q.width) * q.height / (double(last.width) * last.height);
        const double side = double(std::max(q.width, q.height)) / std::max(last.width, last.height);
        const SweepWork base{last.time.work.pixelPlanes * area, last.time.work.lightTexelPlanes * side * side};
        std::vector<TimeSample> samples;
        for (const AutoSample& a : autoSamples_) samples.push_back(a.time);
        const TimeModel model = fitTimeModel(samples);
        const LevelChoice c = chooseLevelForBudget(
            [&](int level) { return model.predict(predictedWork(qualityLevel(level), base, last.setting)); }, budgetMs);
        q.level = c.level;
    }
    const QualitySetting s = qualityLevel(q.level);
    q.slices = s.slices;
    q.lightScale = s.lightScale;
    q.filter = s.filter;
    switch (q.mode) {
        case FrameMode::Moving:
        case FrameMode::Still:
            q.status = fmt::format("{}: {}x{}, {} slices, light_scale {:.2f} (quality auto, level {}, for {:.0f} ms)",
                                   moving_ ? "moving" : "still", q.width, q.height, q.slices, q.lightScale, q.level,
                                   budgetMs);
            break;
        case FrameMode::Refining:
            q.status = fmt::format("refining: {}x{}, {} slices, light_scale {:.2f} (quality auto, calibration {} of {})",
                                   q.width, q.height, q.slices, q.lightScale, autoCalibration_.size() + 1, calibrations);
            break;
        case FrameMode::Refined:
            q.status = fmt::format("refined: {}x{}, {} slices, light_scale {:.2f} (quality auto, level {}, predicted "
                                   "error {:.3g} for {:.3g})",
                                   q.width, q.height, q.slices, q.lightScale, q.level, q.predictedError,
                                   r.targetError > 0.0 ? r.targetError : kDefaultTargetError);
            break;
    }
    return q;
}

void ViewSession::learnAuto(const FrameQuality& q) {
    const double ms = last_.gpuTimeAvailable() ? last_.gpuMs : last_.wallMs;
    autoSamples_.push_back({{measuredWork(last_, q.width, q.height), ms}, qualityLevel(q.level), q.width, q.height});
    if (autoSamples_.size() > 6) autoSamples_.erase(autoSamples_.begin());
    if (q.mode == FrameMode::Refining) {
        autoCalibration_.push_back(last_.image);
        if (autoCalibration_.size() == std::size(kErrorCalibrationLevels)) {
            std::vector<double> refinements;
            for (int level : kErrorCalibrationLevels) refinements.push_back(qualityRefinement(level));
            const ConvergenceEstimate e = estimateConvergence(autoCalibration_, refinements);
            const double target = state_.scene().render.targetError;
            const LevelChoice c = chooseLevelForError(e, target > 0.0 ? target : kDefaultTargetError);
            autoChosen_ = c.level;
            // A level below the last calibration's: that frame is already finer; it stays.
            autoPredictedError_ = e.errorAt(qualityRefinement(std::max(c.level, kErrorCalibrationLevels[2])));
        }
    }
}

FrameQuality ViewSession::choose() const {
    if (state_.scene().render.autoQuality) return chooseAuto();
    const ViewSettings& vs = state_.settings();
    const int baseSlices = state_.scene().render.slices;
    FrameQuality q;
    if (moving_) {
        q.mode = FrameMode::Moving;
        q.scale = vs.resolutionScale * std::min(movingFactor_, vs.movingScale);
        q.slices = std::max(8, baseSlices / 2);
    } else {
        q.scale = vs.resolutionScale;
        const int levels = vs.refine ? vs.refineLevels : 0;
        const int level = std::min(level_, levels);
        q.slices = std::min(kMaxSlices, baseSlices << level);
        q.mode = levels == 0 ? FrameMode::Still : (level < levels ? FrameMode::Refining : FrameMode::Refined);
    }
    q.width = std::clamp(int(std::lround(viewportWidth_ * q.scale)), 1, kMaxImageSize);
    q.height = std::clamp(int(std::lround(viewportHeight_ * q.scale)), 1, kMaxImageSize);
    switch (q.mode) {
        case FrameMode::Moving:
            q.status = fmt::format("moving: resolution {} ({}x{}), {} of {} slices, for {:.0f} fps", scaleText(q.scale),
                                   q.width, q.height, q.slices, baseSlices, vs.targetFps);
            break;
        case FrameMode::Still: q.status = fmt::format("still: {}x{}, {} slices", q.width, q.height, q.slices); break;
        case FrameMode::Refining:
            q.status = fmt::format("refining: {}x{}, {} slices (up to {})", q.width, q.height, q.slices,
                                   std::min(kMaxSlices, baseSlices << vs.refineLevels));
            break;
        case FrameMode::Refined: q.status = fmt::format("refined: {}x{}, {} slices", q.width, q.height, q.slices); break;
    }
    return q;
}

bool ViewSession::frame() {
    const bool changed = state_.revision() != renderedRevision_ || viewportWidth_ != renderedWidth_ ||
                         viewportHeight_ != renderedHeight_;
    if (changed || moving_ || renderedMoving_) {
        level_ = 0;
        converged_ = false;
        autoCalibration_.clear();
        autoChosen_ = -1;
        autoPredictedError_ = -1.0;
    }
    if (!force_ && !changed && !moving_ && converged_ && hasImage()) return false;
    force_ = false;

    FrameQuality q = choose();
    Scene scene = state_.frameScene(q.width, q.height, q.slices);
    if (q.level >= 0) applyQualitySetting(scene, qualityLevel(q.level));
    try {
        RenderOptions options;
        options.passTimings = true;  // the panel shows where the frame's time goes, section by section
        last_ = renderer_->render(scene, options);
        renderError_.clear();
    } catch (const ResourceError& e) {
        renderError_ = e.what();
    }
    quality_ = q;
    renderedRevision_ = state_.revision();
    renderedWidth_ = viewportWidth_;
    renderedHeight_ = viewportHeight_;
    renderedMoving_ = moving_;

    if (q.level >= 0) {
        // quality auto: refined once the calibration chose its level and that level was shown (or
        // the calibration's last frame is already finer); a frame that failed would fail again.
        if (renderError_.empty()) learnAuto(q);
        if (!renderError_.empty() || q.mode == FrameMode::Refined || q.mode == FrameMode::Still)
            converged_ = !moving_;
        else if (q.mode == FrameMode::Refining && autoChosen_ >= 0 && autoChosen_ <= kErrorCalibrationLevels[2]) {
            converged_ = true;
            quality_ = chooseAuto();  // the status says what the calibration chose
        }
        if (moving_) {
            const double budget = 1000.0 / state_.settings().targetFps;
            if (q.level == kMinQualityLevel && last_.wallMs > 1.2 * budget)
                movingFactor_ = std::max(0.125, movingFactor_ * 0.75);
            else if (last_.wallMs < 0.5 * budget) movingFactor_ = std::min(1.0, movingFactor_ * 1.25);
        }
    } else if (moving_) {
        // Keep the frame rate: lower the resolution when a moving frame is slow, raise it again
        // when there is room.
        const double budget = 1000.0 / state_.settings().targetFps;
        if (last_.wallMs > 1.2 * budget) movingFactor_ = std::max(0.125, movingFactor_ * 0.75);
        else if (last_.wallMs < 0.5 * budget) movingFactor_ = std::min(1.0, movingFactor_ * 1.25);
    } else {
        const ViewSettings& vs = state_.settings();
        const int levels = vs.refine ? vs.refineLevels : 0;
        if (level_ >= levels) converged_ = true;
        else ++level_;
    }
    return true;
}

bool ViewSession::pollFile() {
    if (path_.empty()) return false;
    std::error_code ec;
    auto t = std::filesystem::last_write_time(path_, ec);
    if (ec) return false;  // being replaced (editors save by rename); look again later
    const auto size = std::filesystem::file_size(path_, ec);
    if (ec) return false;
    if (stamp_ && *stamp_ == t && size == size_) return false;
    stamp_ = t;
    size_ = size;
    reload();
    return true;
}

void ViewSession::reload() {
    ++reloads_;
    SyntaxTree source;
    LoadResult loaded = loadSceneFile(path_, overrides_, &source);
    diagnostics_.clear();
    for (const auto& d : loaded.diagnostics) diagnostics_.push_back(d.str());
    parseFailed_ = !loaded.ok();
    if (loaded.ok()) {
        state_.setScene(std::move(*loaded.scene));
        state_.setSource(std::move(source));
    }
}

std::string ViewSession::saveScene(const std::string& target) const {
    namespace fs = std::filesystem;
    const std::string text = state_.sceneText();  // throws when it would not load back
    const std::string path = target.empty() ? editedScenePath(path_, state_.scene().name) : target;
    std::error_code ec;
    if (!path_.empty() && fs::equivalent(path, path_, ec))
        throw std::runtime_error(fmt::format("will not overwrite the opened scene {}", path_));
    if (fs::exists(path, ec)) throw std::runtime_error(fmt::format("{} exists; give another name", path));
    const fs::path parent = fs::path(path).parent_path();
    if (!parent.empty() && !fs::is_directory(parent, ec))
        throw std::runtime_error(fmt::format("cannot write {}: no folder {}", path, parent.string()));
    std::ofstream out(path, std::ios::binary);
    out << text;
    out.close();
    if (!out) throw std::runtime_error(fmt::format("cannot write {}", path));
    return path;
}

}  // namespace caustica::view
