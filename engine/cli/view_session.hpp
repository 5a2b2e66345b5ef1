// A viewing session without a window: the ViewState, a Renderer, the choice of resolution and
// slices per frame (refine while still, stay fast while moving) and the watched scene file.
// The window (cmd_view.cpp) and the tests drive it the same way: apply edits, then frame().
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <caustica/dsl/overrides.hpp>
#include <caustica/image.hpp>
#include <caustica/quality.hpp>
#include <caustica/renderer.hpp>

#include "view_state.hpp"

namespace caustica::view {

enum class FrameMode { Still, Refining, Refined, Moving };

// What one frame rendered, and why at that size.
struct FrameQuality {
    FrameMode mode = FrameMode::Still;
    int width = 0, height = 0;  // render size
    int slices = 0;
    double scale = 1.0;         // render size relative to the viewport
    // quality auto (caustica/quality.hpp): the ladder's level and its light grid; -1 otherwise.
    int level = -1;
    double lightScale = 1.0, filter = 1.0;
    double predictedError = -1.0;  // when refined: the error estimated from the refinement's frames
    std::string status;         // e.g. "moving: resolution x0.25 (160x120), 64 of 256 slices"
};

// Where saveScene() puts the edits of the scene at `scenePath` (named `sceneName` when the path is
// empty): the first of DIR/NAME-edited.scene, DIR/NAME-edited-2.scene, ... that does not exist.
std::string editedScenePath(const std::string& scenePath, const std::string& sceneName);

class ViewSession {
public:
    // `path`: the scene file to watch (may be empty: nothing is watched).
    ViewSession(vk::Context& context, ViewState state, std::string path = {});
    ~ViewSession();
    ViewSession(ViewSession&&) noexcept = default;
    ViewSession& operator=(ViewSession&&) noexcept = default;

    ViewState& state() noexcept { return state_; }
    const ViewState& state() const noexcept { return state_; }
    // The one entry point for changes (panel, mouse, tests); throws std::invalid_argument.
    void apply(const Edit& edit) { state_.apply(edit); }

    void setViewport(int width, int height);
    // Whether the user is moving the camera (or dragging a control) during this frame.
    void setMoving(bool moving) { moving_ = moving; }

    // Renders when the picture changed or refinement has more to do; returns whether it did.
    // A ResourceError is caught and reported in error(); the last image stays.
    bool frame();
    // Renders unconditionally (headless --frames N counts every frame).
    void forceNextFrame() { force_ = true; }

    const ImageRGBA& image() const noexcept { return last_.image; }
    const RenderResult& lastResult() const noexcept { return last_; }
    const FrameQuality& quality() const noexcept { return quality_; }
    bool hasImage() const noexcept { return !last_.image.pixels.empty(); }
    const std::string& renderError() const noexcept { return renderError_; }

    // Checks the watched file; reloads it when its time stamp or size changed. Returns true when
    // it reloaded (successfully or not). Parse errors land in diagnostics() and the last good
    // scene stays.
    bool pollFile();
    void reload();
    // The command line's overrides, applied again at every reload (and kept in the saved scene).
    void setOverrides(std::vector<Override> overrides) { overrides_ = std::move(overrides); }
    const std::vector<std::string>& diagnostics() const noexcept { return diagnostics_; }
    bool parseFailed() const noexcept { return parseFailed_; }
    const std::string& path() const noexcept { return path_; }
    int reloads() const noexcept { return reloads_; }

    // Saves the edited scene (ViewState::sceneText) to `target`, or when it is empty to the first of
    // NAME-edited.scene, NAME-edited-2.scene, ... beside the watched file that does not exist yet.
    // Never overwrites a file: not the watched scene, not any other. Returns the path written;
    // throws std::runtime_error saying why it could not.
    std::string saveScene(const std::string& target = {}) const;

private:
    FrameQuality choose() const;
    FrameQuality chooseAuto() const;
    // After a frame of quality auto: its time joins the model, a still frame its image the refinement.
    void learnAuto(const FrameQuality& q);

    vk::Context* context_;
    std::unique_ptr<Renderer> renderer_;
    ViewState state_;
    std::string path_;
    std::optional<std::filesystem::file_time_type> stamp_;
    std::uintmax_t size_ = 0;
    std::vector<Override> overrides_;
    std::vector<std::string> diagnostics_;
    bool parseFailed_ = false;
    int reloads_ = 0;

    int viewportWidth_ = 640, viewportHeight_ = 480;
    bool moving_ = false;
    bool force_ = false;
    double movingFactor_ = 1.0;  // adapts so that moving frames keep ViewSettings::targetFps
    int level_ = 0;              // refinement level of the next still frame
    bool converged_ = false;
    // quality auto: the last frames' times (for the moving frames' budget), the still frames of the
    // error calibration so far, and the level they chose.
    struct AutoSample {
        TimeSample time;
        QualitySetting setting;
        int width = 0, height = 0;
    };
    std::vector<AutoSample> autoSamples_;
    std::vector<ImageRGBA> autoCalibration_;
    int autoChosen_ = -1;
    double autoPredictedError_ = -1.0;
    std::uint64_t renderedRevision_ = ~0ull;
    int renderedWidth_ = 0, renderedHeight_ = 0;
    bool renderedMoving_ = false;
    RenderResult last_;
    FrameQuality quality_;
    std::string renderError_;
};

}  // namespace caustica::view
