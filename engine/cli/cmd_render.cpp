// `caustica render SCENE [-o FILE] [--width W --height H --slices N] [--quality auto|fixed]
//  [--error E] [--budget MS] [--set key=value]... [--device D] [--validate] [--quiet]`: renders a scene file with the GPU plane sweep and writes
// the image (EXR, HDR, PFM: linear floats; PNG and the others: 8-bit sRGB). Exit codes: 0 rendered;
// 2 the scene, an option, the output's extension or the requested size is invalid for this device;
// 1 the device or the file failed, or validation (--validate, CAUSTICA_VALIDATE=1) reported anything.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include <fmt/format.h>

#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/image.hpp>
#include <caustica/quality.hpp>
#include <caustica/renderer.hpp>
#include <caustica/vk/context.hpp>

#include "command.hpp"
#include "command_common.hpp"

namespace caustica::cli {

namespace {

struct RenderCliOptions {
    std::string scene;
    std::string output;
    std::optional<int> width, height, slices;
    std::optional<std::string> quality, error, budget;  // checked as the scene's values are
    std::vector<std::string> sets;
    std::string device;
    bool validate = false;
    bool quiet = false;
};

// "[##########..........]  123/256 planes" redrawn in place on a terminal.
class ProgressBar {
public:
    explicit ProgressBar(bool enabled) : enabled_(enabled) {}
    ~ProgressBar() { finish(); }
    // Shown before the bar, e.g. "quality auto, render 2".
    void setLabel(std::string label) { label_ = std::move(label); }
    void update(int done, int total) {
        if (!enabled_ || total <= 0) return;
        constexpr int kWidth = 30;
        const int filled = int(double(kWidth) * done / total);
        fmt::print(stderr, "\r{}[{}{}] {:>5}/{} planes", label_.empty() ? "" : label_ + " ",
                   std::string(std::size_t(filled), '#'), std::string(std::size_t(kWidth - filled), '.'), done, total);
        std::fflush(stderr);
        drawn_ = true;
    }
    void finish() {
        if (drawn_) fmt::print(stderr, "\r{}\r", std::string(60 + label_.size() + 1, ' '));
        drawn_ = false;
    }

private:
    bool enabled_;
    bool drawn_ = false;
    std::string label_;
};

// The light the forward transport could not follow, per light, as fractions of the light's flux
// into the bounds; nothing when none.
void printLedger(const RenderResult& result) {
    for (std::size_t l = 0; l < result.lightLedger.size(); ++l) {
        const LightLedger& ledger = result.lightLedger[l];
        if (!(ledger.reflected > 0.0 || ledger.turnedBack > 0.0) || !(ledger.intoBounds > 0.0)) continue;
        fmt::print("light {}: not followed by the sweep: {:.2f}% of its light into the bounds reflected at interfaces, "
                   "{:.2f}% turned back against the sweep\n",
                   l + 1, 100.0 * ledger.reflected / ledger.intoBounds, 100.0 * ledger.turnedBack / ledger.intoBounds);
    }
}

// --quality, --error and --budget as the scene's render.quality, .error and .budget, labelled as
// typed, before the --set arguments (which have the last word). --error or --budget alone turn
// quality auto on; with --quality fixed they are refused.
std::optional<std::vector<std::string>> qualityOverrides(const RenderCliOptions& options) {
    if (options.quality && *options.quality == "fixed" && (options.error || options.budget)) {
        fmt::print(stderr, "caustica render: error: --quality fixed with {}: a target error or a budget needs "
                           "--quality auto\n",
                   options.error ? "--error" : "--budget");
        return std::nullopt;
    }
    std::vector<std::string> sets;
    if (options.quality) sets.push_back("quality=" + *options.quality);
    else if (options.error || options.budget) sets.push_back("quality=auto");
    if (options.error) sets.push_back("error=" + *options.error);
    if (options.budget) sets.push_back("budget=" + *options.budget);
    return sets;
}

int runRender(const RenderCliOptions& options) {
    // Scene and overrides: anything wrong here is the input's fault (exit 2).
    const std::optional<std::vector<std::string>> qualitySets = qualityOverrides(options);
    if (!qualitySets) return kExitInvalid;
    std::vector<Override> overrides = commandOverrides(options.width, options.height, options.slices, {});
    const std::pair<const char*, const std::optional<std::string>*> labelled[] = {
        {"quality", &options.quality}, {"error", &options.error}, {"budget", &options.budget}};
    for (const std::string& set : *qualitySets) {
        const std::string key = set.substr(0, set.find('='));
        std::string label = "--quality auto";  // implied by --error or --budget
        for (auto& [name, value] : labelled)
            if (key == name && *value) label = fmt::format("--{} {}", name, **value);
        overrides.push_back({"render." + key, set.substr(set.find('=') + 1), label});
    }
    for (const auto& s : options.sets) overrides.push_back(setArgument(s));
    LoadResult loadedScene = loadSceneFile(options.scene, overrides);
    for (const auto& d : loadedScene.diagnostics) fmt::print(stderr, "{}\n", d.str());
    if (!loadedScene.ok()) return kExitInvalid;
    Scene scene = std::move(*loadedScene.scene);
    if (scene.render.autoQuality && options.slices)
        fmt::print(stderr, "caustica render: warning: --slices {} has no effect with quality auto (it chooses the "
                           "slices)\n",
                   *options.slices);

    std::string output = options.output;
    if (output.empty()) output = "out/" + (scene.name.empty() ? std::string("render") : scene.name) + ".png";
    try {
        checkImageExtension(output);  // before the render, not after it
    } catch (const ImageIoError& e) {
        fmt::print(stderr, "caustica render: error: {}\n", e.what());
        return kExitInvalid;
    }

    int openCode = kExitOk;
    std::unique_ptr<vk::Context> context = openContext("render", options.device, options.validate, options.quiet, openCode);
    if (!context) return openCode;

    RenderResult result;
    try {
        Renderer renderer(*context);
        ProgressBar bar(!options.quiet && isatty(STDERR_FILENO));
        RenderOptions renderOptions;
        renderOptions.progress = [&bar](int done, int total) { bar.update(done, total); };
        if (scene.render.autoQuality) {
            // The chooser's renders one after the other: a new one starts when the planes done fall.
            int renders = 0, lastDone = 0;
            renderOptions.progress = [&](int done, int total) {
                if (renders == 0 || done < lastDone) bar.setLabel(fmt::format("quality auto, render {}", ++renders));
                lastDone = done;
                bar.update(done, total);
            };
            QualityChoice choice = chooseQuality(renderer, scene, {scene.render.targetError, scene.render.budgetMs},
                                                 renderOptions);
            applyQualitySetting(scene, choice.setting);
            result = std::move(*choice.result);
            bar.finish();
            if (!options.quiet) fmt::print("{}\n", describeQualityChoice(choice));
            for (const std::string& w : choice.warnings) fmt::print(stderr, "caustica render: warning: {}\n", w);
        } else {
            result = renderer.render(scene, renderOptions);
        }
        bar.finish();
    } catch (const ResourceError& e) {
        fmt::print(stderr, "caustica render: error: {}\n", e.what());
        validationExitCode("render", *context);
        return kExitInvalid;
    }

    try {
        const std::filesystem::path parent = std::filesystem::path(output).parent_path();
        if (!parent.empty()) std::filesystem::create_directories(parent);
        writeImage(output, result.image);
    } catch (const std::exception& e) {
        fmt::print(stderr, "caustica render: error: {}\n", e.what());
        return kExitFailure;
    }

    if (!options.quiet) {
        fmt::print("size: {}x{}, {} slices, {} light{}\n", result.image.width, result.image.height, result.planes,
                   scene.lights.size(), scene.lights.size() == 1 ? "" : "s");
        if (result.gpuTimeAvailable())
            fmt::print("gpu: {:.2f} ms sweep ({} dispatches, {} barriers, {} submissions)\n", result.gpuMs,
                       result.dispatches, result.barriers, result.submissions);
        else
            fmt::print("gpu: time unavailable (no timestamps on this queue) ({} dispatches, {} barriers, {} "
                       "submissions)\n",
                       result.dispatches, result.barriers, result.submissions);
        fmt::print("wall: {:.2f} ms\n", result.wallMs);
        if (result.meshTriangles > 0)
            fmt::print("meshes: {} triangles, their hierarchy built in {:.1f} ms (Embree)\n", result.meshTriangles,
                       result.bvhBuildMs);
        if (!result.depositsLeftOut.empty())
            fmt::print("note: the receivers look the light up on the plane before them: their deposits do not fit ({})\n",
                       result.depositsLeftOut);
        if (result.mediumStride > 1)
            fmt::print("note: the media's single scattering is gathered once per {} plane steps (a record per plane "
                       "step would not fit; docs/method.md, \"Participating media\")\n",
                       result.mediumStride);
        if (result.viewRecordsDropped > 0)
            fmt::print("warning: {} of the view rays' {} light queries were left out (their pool was full): some "
                       "highlights or some of the media's in-scattering are missing\n",
                       result.viewRecordsDropped, result.viewRecords + result.viewRecordsDropped);
        printLedger(result);
        fmt::print("wrote {}\n", output);
    }
    std::fflush(stdout);
    return context->validationEnabled() ? validationExitCode("render", *context) : kExitOk;
}

const RegisterCommand registerRender(30, [](CLI::App& app) -> std::function<int()> {
    auto options = std::make_shared<RenderCliOptions>();
    CLI::App* sub = app.add_subcommand("render", "Render a scene file with the GPU plane sweep");
    sub->add_option("scene", options->scene, "Scene file")->required();
    sub->add_option("-o,--output", options->output,
                    "Image to write, by its extension: " + describeWritableImageFormats() +
                        " (default out/<scene>.png)");
    sub->add_option("--width", options->width, "Image width in pixels (overrides the scene)");
    sub->add_option("--height", options->height, "Image height in pixels (overrides the scene)");
    sub->add_option("--slices", options->slices, "Number of planes of the sweep (overrides the scene)");
    sub->add_option("--quality", options->quality,
                    "auto: choose slices, light_scale and filter for --error or --budget (docs/quality.md); fixed: "
                    "the scene's own (overrides the scene's render.quality)")
        ->type_name("auto|fixed");
    sub->add_option("--error", options->error,
                    "Target mean relative error against the converged sweep, in (0, 1] (implies --quality auto; "
                    "default 0.02)")
        ->type_name("E");
    sub->add_option("--budget", options->budget,
                    "GPU time of the render in milliseconds (implies --quality auto); with --error the budget wins "
                    "where the error would need more")
        ->type_name("MS");
    sub->add_option("--set", options->sets,
                    "Override any scene value, PATH=VALUE: a render key (width, slices, ...), render.KEY, camera.fov, "
                    "camera.eye=0,2,3, light.N.KEY, environment.radiance, bounds.min, material.NAME.KEY, "
                    "material.NAME.transfer.N.KEY, object.NAME.KEY, object.NAME.shape.N.KEY (docs/scene-language.md, \"Overrides\")")
        ->take_all();
    sub->add_option("--device", options->device, "Vulkan device: index or part of its name (see `caustica devices`)");
    sub->add_flag("--validate", options->validate,
                  "Run with the Vulkan validation layer; any message fails the command (also CAUSTICA_VALIDATE=1)");
    sub->add_flag("-q,--quiet", options->quiet, "Print nothing but errors");
    return [sub, options]() { return sub->parsed() ? runRender(*options) : -1; };
});

}  // namespace

}  // namespace caustica::cli
