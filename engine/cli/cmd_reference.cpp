// `caustica reference SCENE [-o FILE] [--spp N | --time S] [--seed N] [--width W --height H]
//  [--light-paths K] [--photon-radius PX] [--max-depth D] [--coverage FILE] [--set key=value]... [--device D] [--validate]
//  [--quiet]`:
// renders the physically based reference of a scene (camera paths with next-event estimation,
// light tracing and photon density estimation behind glass; see docs/reference.md) and writes it (EXR: linear floats; PNG and others:
// 8-bit sRGB). A progress bar on stderr shows the passes, the elapsed time and the estimate.
// Ctrl-C finishes the submission in flight and writes what has been accumulated; a second Ctrl-C
// ends the program at once. Exit codes: 0 written (also after Ctrl-C); 2 the scene or an option
// is invalid; 1 the device or the file failed, or validation reported anything.
#include <atomic>
#include <csignal>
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
#include <caustica/reference.hpp>
#include <caustica/vk/context.hpp>
#include <caustica/vk/error.hpp>

#include "command.hpp"
#include "command_common.hpp"

namespace caustica::cli {

namespace {

struct ReferenceCliOptions {
    std::string scene;
    std::string output;
    std::string coverage;
    std::optional<int> spp;
    std::optional<double> time;
    std::uint64_t seed = 1;
    std::optional<int> width, height;
    double lightPaths = 1.0;
    double photonRadius = ReferenceOptions{}.photonRadius;
    int maxDepth = 16;
    std::vector<std::string> sets;
    std::string device;
    bool validate = false;
    bool quiet = false;
};

std::atomic<bool> interrupted{false};

extern "C" void onInterrupt(int) {
    interrupted.store(true);
    std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the program
}

std::string formatSeconds(double s) {
    if (s < 60.0) return fmt::format("{:.1f} s", s);
    const int m = int(s / 60.0);
    return fmt::format("{}m{:02d}s", m, int(s - 60.0 * m));
}

// "[######........] 12/64 spp  3.2 s of ~17.0 s" redrawn in place on a terminal.
class ReferenceProgressBar {
public:
    explicit ReferenceProgressBar(bool enabled) : enabled_(enabled) {}
    ~ReferenceProgressBar() { finish(); }
    void update(const ReferenceProgress& p) {
        if (!enabled_) return;
        constexpr int kWidth = 24;
        const double fraction = p.estimatedSeconds > 0.0 ? std::min(1.0, p.elapsedSeconds / p.estimatedSeconds) : 0.0;
        const int filled = int(kWidth * fraction);
        const std::string samples =
            p.targetPasses > 0 ? fmt::format("{}/{} spp", p.passes, p.targetPasses) : fmt::format("{} spp", p.passes);
        const std::string line = fmt::format("\r[{}{}] {}  {} of ~{}  ({:.2f}M light paths)",
                                             std::string(std::size_t(filled), '#'),
                                             std::string(std::size_t(kWidth - filled), '.'), samples,
                                             formatSeconds(p.elapsedSeconds), formatSeconds(p.estimatedSeconds),
                                             double(p.lightPaths) * 1e-6);
        fmt::print(stderr, "{}{}", line, std::string(line.size() < last_ ? last_ - line.size() : 0, ' '));
        last_ = line.size();
        std::fflush(stderr);
    }
    void finish() {
        if (enabled_ && last_ > 0) fmt::print(stderr, "\r{}\r", std::string(last_, ' '));
        last_ = 0;
    }

private:
    bool enabled_;
    std::size_t last_ = 0;
};

int runReference(const ReferenceCliOptions& options) {
    std::optional<Scene> loaded =
        loadSceneWithOverrides("reference", options.scene, options.width, options.height, std::nullopt, options.sets);
    if (!loaded) return kExitInvalid;
    Scene scene = std::move(*loaded);

    ReferenceOptions reference;
    reference.seed = options.seed;
    reference.lightPathsPerPixel = options.lightPaths;
    reference.photonRadius = options.photonRadius;
    reference.maxDepth = options.maxDepth;
    if (options.time) {
        reference.timeSeconds = *options.time;
        reference.spp = options.spp.value_or(0);
    } else {
        reference.spp = options.spp.value_or(64);
    }

    std::string output = options.output;
    if (output.empty())
        output = "out/" + (scene.name.empty() ? std::string("scene") : scene.name) + "-reference.exr";
    try {
        checkImageExtension(output);  // before the render, not after it
        if (!options.coverage.empty()) checkImageExtension(options.coverage);
    } catch (const ImageIoError& e) {
        fmt::print(stderr, "caustica reference: error: {}\n", e.what());
        return kExitInvalid;
    }

    int openCode = kExitOk;
    std::unique_ptr<vk::Context> context = openContext("reference", options.device, options.validate, options.quiet, openCode);
    if (!context) return openCode;

    ImageRGBA image, coverage;
    ReferenceStats stats;
    {
        ReferenceProgressBar bar(!options.quiet && isatty(STDERR_FILENO));
        reference.progress = [&bar](const ReferenceProgress& p) { bar.update(p); };
        reference.cancel = &interrupted;
        interrupted = false;
        auto previous = std::signal(SIGINT, onInterrupt);
        try {
            ReferenceRenderer renderer(*context);
            image = renderer.render(scene, reference);
            stats = renderer.lastStats();
            coverage = renderer.lastCoverage();
        } catch (const std::invalid_argument& e) {
            std::signal(SIGINT, previous);
            bar.finish();
            fmt::print(stderr, "caustica reference: error: {}\n", e.what());
            return kExitInvalid;
        }
        std::signal(SIGINT, previous);
        bar.finish();
    }

    try {
        const std::filesystem::path parent = std::filesystem::path(output).parent_path();
        if (!parent.empty()) std::filesystem::create_directories(parent);
        writeImage(output, image);
        if (!options.coverage.empty()) {
            const std::filesystem::path coverageParent = std::filesystem::path(options.coverage).parent_path();
            if (!coverageParent.empty()) std::filesystem::create_directories(coverageParent);
            writeImage(options.coverage, coverage);
        }
    } catch (const std::exception& e) {
        fmt::print(stderr, "caustica reference: error: {}\n", e.what());
        return kExitFailure;
    }
    if (!options.quiet) {
        fmt::print("size: {}x{}, {} spp{}, {} camera paths, {} light paths, {} submissions\n", image.width,
                   image.height, stats.passes, stats.cancelled ? " (interrupted)" : "", stats.cameraPaths,
                   stats.lightPaths, stats.submissions);
        fmt::print("wall: {:.2f} s\n", stats.seconds);
        fmt::print("wrote {}\n", output);
        if (!options.coverage.empty()) fmt::print("wrote {}\n", options.coverage);
    }
    std::fflush(stdout);
    return context->validationEnabled() ? validationExitCode("reference", *context) : kExitOk;
}

const RegisterCommand registerReference(40, [](CLI::App& app) -> std::function<int()> {
    auto options = std::make_shared<ReferenceCliOptions>();
    CLI::App* sub = app.add_subcommand(
        "reference", "Render the physically based reference of a scene (path and light tracing; slow, converging)");
    sub->add_option("scene", options->scene, "Scene file")->required();
    sub->add_option("-o,--output", options->output,
                    "Image to write, by its extension: " + describeWritableImageFormats() +
                        " (default out/<scene>-reference.exr)");
    sub->add_option("--coverage", options->coverage,
                    "Also write the pixels the reference covers (the fraction of samples its estimators "
                    "cover completely; a mask for `caustica compare --mask`)");
    auto* spp = sub->add_option("--spp", options->spp, "Passes (camera samples per pixel) to run (default 64)")
                    ->check(positiveNumber());
    sub->add_option("--time", options->time, "Run for this many seconds instead (--spp then caps the passes)")
        ->check(positiveNumber());
    (void)spp;
    sub->add_option("--seed", options->seed, "Seed of the random numbers: the same seed, the same image")
        ->capture_default_str();
    sub->add_option("--width", options->width, "Image width in pixels (overrides the scene)");
    sub->add_option("--height", options->height, "Image height in pixels (overrides the scene)");
    sub->add_option("--light-paths", options->lightPaths, "Light paths per pixel and pass")
        ->check(nonNegativeNumber())
        ->capture_default_str();
    sub->add_option("--photon-radius", options->photonRadius,
                    "Photon gather radius of the first pass for what is seen through glass, in pixels at the "
                    "scene's distance (shrinks as pass^-1/6; 0: off)")
        ->check(nonNegativeNumber())
        ->capture_default_str();
    sub->add_option("--max-depth", options->maxDepth, "Interactions per path")
        ->check(CLI::Range(1, 1024))
        ->capture_default_str();
    sub->add_option("--set", options->sets, "Override any scene value, PATH=VALUE (as for `caustica render`: width=320, camera.fov=30, "
                    "material.glass.ior=1.33, ...)")->take_all();
    sub->add_option("--device", options->device, "Vulkan device: index or part of its name (see `caustica devices`)");
    sub->add_flag("--validate", options->validate,
                  "Run with the Vulkan validation layer; any message fails the command (also CAUSTICA_VALIDATE=1)");
    sub->add_flag("-q,--quiet", options->quiet, "Print nothing but errors");
    return [sub, options]() { return sub->parsed() ? runReference(*options) : -1; };
});

}  // namespace

}  // namespace caustica::cli
