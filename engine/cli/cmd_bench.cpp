// `caustica bench [SCENES...] [--sizes WxH,...] [--slices N] [--runs N] [--warmup N] [--csv FILE]
//  [--json FILE] [--compare-general] [--quick] [--set key=value]... [--device D]`: renders scenes
// (default: the paper's figures, samples/fig*.scene) at the paper's sizes with the scenes' slices and prints, per
// configuration, the GPU time of the light passes and of the view passes (timestamps around each
// pass), their total and the wall time: median and range over the runs after warm-up. With
// --compare-general the general pipelines (no specialization, no skipping) run beside the
// specialized ones in the same process, runs alternating, and the ratio general / specialized is
// printed (JSON field `ratio`). Not a test: nothing here asserts a time.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/features.hpp>
#include <caustica/renderer.hpp>
#include <caustica/vk/context.hpp>

#include "command.hpp"
#include "command_common.hpp"

namespace caustica::cli {

namespace {

struct BenchCliOptions {
    std::vector<std::string> scenes;
    std::string sizes;
    std::optional<int> slices;
    int runs = 3;
    int warmup = 1;
    std::string csv, json;
    bool compareGeneral = false;
    bool probe = false;
    bool quick = false;
    std::vector<std::string> sets;
    std::string device;
};

struct Size {
    int width, height;
};

std::vector<Size> parseSizes(const std::string& text) {
    std::vector<Size> sizes;
    std::stringstream in(text);
    std::string item;
    while (std::getline(in, item, ',')) {
        Size s{};
        char x = 0;
        std::stringstream one(item);
        if (!(one >> s.width >> x >> s.height) || (x != 'x' && x != 'X') || s.width <= 0 || s.height <= 0 ||
            !one.eof())
            throw std::invalid_argument(fmt::format("--sizes: '{}' is not WIDTHxHEIGHT", item));
        if (s.width > kMaxImageSize || s.height > kMaxImageSize)
            throw std::invalid_argument(
                fmt::format("--sizes: '{}': width and height must be at most {}", item, kMaxImageSize));
        sizes.push_back(s);
    }
    if (sizes.empty()) throw std::invalid_argument("--sizes: no size given");
    return sizes;
}

struct Stat {
    double median = -1.0, min = -1.0, max = -1.0;
};

Stat stat(std::vector<double> v) {
    Stat s;
    if (v.empty()) return s;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    s.median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
    s.min = v.front();
    s.max = v.back();
    return s;
}

struct Samples {
    std::vector<double> light, view, gpu, wall;
    std::vector<std::vector<double>> sections;  // per named section of the sweep (RenderResult::sections)
};

// One named section of the sweep: its GPU time over the runs and its dispatches in one run.
struct SectionRow {
    std::string name;
    Stat ms;
    std::uint64_t dispatches = 0;
};

struct Row {
    std::string scene, mode, features, specialization;
    int width = 0, height = 0, slices = 0, lights = 0, firstPlane = 0, lastPlane = 0, runs = 0, warmup = 0;
    Stat light, view, gpu, wall;
    std::vector<SectionRow> sections;
    double nsPerPixelPlane = -1.0;  // GPU total / (pixels x slices)
    std::optional<double> ratio;    // general / specialized, on both rows of a comparison
    Stat probe;                     // --probe: the floor kernel's GPU time
    std::optional<double> probeRatio;  // the sweep's GPU time / the floor's
};

nlohmann::json toJson(const Stat& s) { return {{"median", s.median}, {"min", s.min}, {"max", s.max}}; }

std::string ms(const Stat& s) {
    if (s.median < 0.0) return "n/a";
    return fmt::format("{:.1f} [{:.1f}-{:.1f}]", s.median, s.min, s.max);
}

// The sizes of --sizes, or of --quick, or the paper's; prints why and returns nothing when invalid.
std::optional<std::vector<Size>> chooseSizes(const BenchCliOptions& options) {
    try {
        return parseSizes(!options.sizes.empty() ? options.sizes
                          : options.quick       ? std::string("96x72,160x120")
                                                : std::string("640x480,800x600,1024x768"));
    } catch (const std::invalid_argument& e) {
        fmt::print(stderr, "caustica bench: error: {}\n", e.what());
        return std::nullopt;
    }
}

// Loads every scene (printing its diagnostics) with --slices, then --set (as render and view apply
// them: --set has the last word), then --quick's cap; returns false when one is invalid.
bool loadScenes(const BenchCliOptions& options, const std::vector<std::string>& files, std::vector<Scene>& scenes) {
    for (const auto& file : files) {
        std::optional<Scene> loaded = loadSceneWithOverrides("bench", file, std::nullopt, std::nullopt, options.slices, options.sets);
        if (!loaded) {
            // A --set error is located at the argument: among several scenes, say whose it is.
            if (files.size() > 1) fmt::print(stderr, "caustica bench: error: {} cannot be loaded with these options\n", file);
            return false;
        }
        Scene scene = std::move(*loaded);
        try {
            if (!options.slices && options.quick) applyOverride(scene, "slices", std::to_string(std::min(scene.render.slices, 64)));
        } catch (const std::invalid_argument& e) {
            fmt::print(stderr, "caustica bench: error: {}\n", e.what());
            return false;
        }
        scenes.push_back(std::move(scene));
    }
    return true;
}

// Opens the context and prints the device and how the times are taken; on failure prints why,
// sets `exitCode` and returns null.
std::unique_ptr<vk::Context> openBenchContext(const BenchCliOptions& options, int& exitCode) {
    vk::ContextOptions contextOptions;
    contextOptions.device = options.device;
    std::unique_ptr<vk::Context> context;
    try {
        context = std::make_unique<vk::Context>(contextOptions);
    } catch (const vk::DeviceSelectionError& e) {
        fmt::print(stderr, "caustica bench: error: {}\n", e.what());
        exitCode = options.device.empty() ? kExitFailure : kExitInvalid;
        return nullptr;
    }
    const vk::DeviceInfo& device = context->deviceInfo();
    fmt::print("device: {} ({}, {})\n", device.name, vk::deviceTypeName(device.type), device.driver);
    fmt::print("runs: {} after {} warm-up; times in ms: median [min-max]\n", options.runs, options.warmup);
    if (!context->timestampsSupported()) fmt::print("note: no timestamps on this queue: GPU times are n/a\n");
    std::fflush(stdout);
    return context;
}

// A set of pipelines timed on a configuration, and what its runs measured.
struct Mode {
    std::string name;
    RenderOptions render;
    Samples samples;
    RenderResult last;
};

// The specialized pipelines, after the general ones (no specialization, no skipping) with
// --compare-general; both with pass timings.
std::vector<Mode> benchModes(bool compareGeneral) {
    std::vector<Mode> modes;
    if (compareGeneral) {
        Mode general{"general", {}, {}, {}};
        general.render.specialize = false;
        general.render.skipEmptyPlanes = false;
        general.render.skipEmptyPixels = false;
        general.render.skipLightOutsideBounds = false;
        general.render.skipInvisibleLight = false;
        general.render.skipStraightLight = false;
        modes.push_back(std::move(general));
    }
    modes.push_back({"specialized", {}, {}, {}});
    for (auto& m : modes) m.render.passTimings = true;
    return modes;
}

// The warm-up and the timed runs of every mode on `scene`, alternating, so that a machine that
// slows down or speeds up over time affects both alike (and the floor kernel, with --probe).
// Returns false, after printing why, when the scene does not fit the device.
bool timeModes(Renderer& renderer, const Scene& scene, const Size& size, const BenchCliOptions& options,
               std::vector<Mode>& modes, std::vector<double>& probeMs) {
    for (int run = 0; run < options.warmup + options.runs; ++run) {
        if (options.probe) {
            const ProbeResult p = renderer.probe(scene);
            if (run >= options.warmup && p.gpuMs >= 0.0) probeMs.push_back(p.gpuMs);
        }
        for (auto& m : modes) {
            RenderResult r;
            try {
                r = renderer.render(scene, m.render);
            } catch (const ResourceError& e) {
                fmt::print(stderr, "caustica bench: error: {} at {}x{}: {}\n", scene.name, size.width, size.height,
                           e.what());
                return false;
            }
            if (run >= options.warmup) {
                if (r.lightMs >= 0.0) m.samples.light.push_back(r.lightMs);
                if (r.viewMs >= 0.0) m.samples.view.push_back(r.viewMs);
                if (r.gpuMs >= 0.0) m.samples.gpu.push_back(r.gpuMs);
                m.samples.sections.resize(r.sections.size());
                for (std::size_t i = 0; i < r.sections.size(); ++i)
                    if (r.sections[i].ms >= 0.0) m.samples.sections[i].push_back(r.sections[i].ms);
                m.samples.wall.push_back(r.wallMs);
            }
            m.last = std::move(r);
        }
    }
    return true;
}

Row rowOf(const Mode& m, const Scene& scene, const Size& size, const BenchCliOptions& options,
          const std::vector<double>& probeMs) {
    Row row;
    row.scene = scene.name;
    row.mode = m.name;
    row.features = describe(deriveFeatures(scene));
    row.specialization = m.last.specialization;
    row.width = size.width;
    row.height = size.height;
    row.slices = m.last.planes;
    row.lights = int(scene.lights.size());
    row.firstPlane = m.last.firstPlane;
    row.lastPlane = m.last.lastPlane;
    row.runs = options.runs;
    row.warmup = options.warmup;
    row.light = stat(m.samples.light);
    row.view = stat(m.samples.view);
    row.gpu = stat(m.samples.gpu);
    row.wall = stat(m.samples.wall);
    for (std::size_t i = 0; i < m.last.sections.size(); ++i)
        row.sections.push_back({m.last.sections[i].name,
                                stat(i < m.samples.sections.size() ? m.samples.sections[i] : std::vector<double>{}),
                                m.last.sections[i].dispatches});
    const double t = row.gpu.median >= 0.0 ? row.gpu.median : row.wall.median;
    row.nsPerPixelPlane = t * 1e6 / (double(size.width) * size.height * std::max(1, row.slices));
    row.probe = stat(probeMs);
    if (row.probe.median > 0.0 && row.gpu.median >= 0.0) row.probeRatio = row.gpu.median / row.probe.median;
    return row;
}

// One configuration's rows, one per mode; with two modes both carry the ratio general / specialized.
// Nothing when the scene does not fit the device.
std::optional<std::vector<Row>> benchConfiguration(Renderer& renderer, const Scene& scene, const Size& size,
                                                   const BenchCliOptions& options) {
    std::vector<Mode> modes = benchModes(options.compareGeneral);
    std::vector<double> probeMs;
    if (!timeModes(renderer, scene, size, options, modes, probeMs)) return std::nullopt;
    std::vector<Row> group;
    for (const auto& m : modes) group.push_back(rowOf(m, scene, size, options, probeMs));
    if (group.size() == 2) {
        const double g = group[0].gpu.median >= 0 ? group[0].gpu.median : group[0].wall.median;
        const double s = group[1].gpu.median >= 0 ? group[1].gpu.median : group[1].wall.median;
        if (s > 0.0) group[0].ratio = group[1].ratio = g / s;
    }
    return group;
}

void printRow(const Row& row) {
    fmt::print("{} {}x{} {} slices {} light{} {}: light {} | view {} | gpu {} | wall {} | {:.1f} ns/pixel/plane "
               "| planes {}-{}{}\n",
               row.scene, row.width, row.height, row.slices, row.lights, row.lights == 1 ? "" : "s", row.mode,
               ms(row.light), ms(row.view), ms(row.gpu), ms(row.wall), row.nsPerPixelPlane, row.firstPlane,
               row.lastPlane,
               row.ratio && row.mode == "specialized" ? fmt::format(" | ratio general/specialized {:.2f}", *row.ratio)
                                                      : std::string());
    std::string sections;
    for (const SectionRow& sec : row.sections)  // the transport's own sections (the JSON has them all)
        if (sec.dispatches > 0)
            sections += fmt::format("{}{} {} ({} dispatch{})", sections.empty() ? "" : " | ", sec.name, ms(sec.ms),
                                    sec.dispatches, sec.dispatches == 1 ? "" : "es");
    if (!sections.empty()) fmt::print("  sections: {}\n", sections);
    if (row.probeRatio)
        fmt::print("  floor (--probe): {} ms, {:.1f} ns/pixel/plane; the sweep is {:.1f}x the floor\n", ms(row.probe),
                   row.probe.median * 1e6 / (double(row.width) * row.height * std::max(1, row.slices)),
                   *row.probeRatio);
    std::fflush(stdout);
}

void writeJson(const std::string& path, const vk::DeviceInfo& device, const BenchCliOptions& options,
               const std::vector<Row>& rows) {
    nlohmann::json j;
    j["device"] = device.name;
    j["driver"] = device.driver;
    j["runs"] = options.runs;
    j["warmup"] = options.warmup;
    j["results"] = nlohmann::json::array();
    for (const Row& r : rows) {
        nlohmann::json o = {{"scene", r.scene},       {"mode", r.mode},
                            {"width", r.width},       {"height", r.height},
                            {"slices", r.slices},     {"lights", r.lights},
                            {"first_plane", r.firstPlane}, {"last_plane", r.lastPlane},
                            {"features", r.features}, {"specialization", r.specialization},
                            {"light_ms", toJson(r.light)}, {"view_ms", toJson(r.view)},
                            {"gpu_ms", toJson(r.gpu)},     {"wall_ms", toJson(r.wall)},
                            {"ns_per_pixel_plane", r.nsPerPixelPlane}};
        o["sections"] = nlohmann::json::array();
        for (const SectionRow& sec : r.sections)
            o["sections"].push_back({{"name", sec.name}, {"ms", toJson(sec.ms)}, {"dispatches", sec.dispatches}});
        if (r.ratio) o["ratio"] = *r.ratio;
        if (r.probeRatio) {
            o["probe_ms"] = toJson(r.probe);
            o["probe_ratio"] = *r.probeRatio;
        }
        j["results"].push_back(std::move(o));
    }
    std::ofstream out(path);
    out << j.dump(2) << "\n";
    if (!out) throw std::runtime_error("cannot write " + path);
}

void writeCsv(const std::string& path, const vk::DeviceInfo& device, const std::vector<Row>& rows) {
    std::ofstream out(path);
    out << "device,scene,mode,width,height,slices,lights,first_plane,last_plane,runs,warmup,"
           "light_ms_median,light_ms_min,light_ms_max,view_ms_median,view_ms_min,view_ms_max,"
           "gpu_ms_median,gpu_ms_min,gpu_ms_max,wall_ms_median,wall_ms_min,wall_ms_max,ns_per_pixel_plane,ratio\n";
    for (const Row& r : rows) {
        out << fmt::format("\"{}\",{},{},{},{},{},{},{},{},{},{}", device.name, r.scene, r.mode, r.width, r.height,
                           r.slices, r.lights, r.firstPlane, r.lastPlane, r.runs, r.warmup);
        for (const Stat* s : {&r.light, &r.view, &r.gpu, &r.wall})
            out << fmt::format(",{:.3f},{:.3f},{:.3f}", s->median, s->min, s->max);
        out << fmt::format(",{:.3f},{}\n", r.nsPerPixelPlane, r.ratio ? fmt::format("{:.4f}", *r.ratio) : "");
    }
    if (!out) throw std::runtime_error("cannot write " + path);
}

int runBench(const BenchCliOptions& options) {
    const std::optional<std::vector<Size>> sizes = chooseSizes(options);
    if (!sizes) return kExitInvalid;
    if (options.runs < 1 || options.warmup < 0) {
        fmt::print(stderr, "caustica bench: error: --runs must be at least 1 and --warmup at least 0\n");
        return kExitInvalid;
    }
    const std::vector<std::string> files = options.scenes.empty() ? paperSampleScenes() : options.scenes;
    if (files.empty()) {
        fmt::print(stderr, "caustica bench: error: no scenes given and no samples/fig*.scene found\n");
        return kExitInvalid;
    }
    std::vector<Scene> scenes;
    if (!loadScenes(options, files, scenes)) return kExitInvalid;

    int openCode = kExitOk;
    const std::unique_ptr<vk::Context> context = openBenchContext(options, openCode);
    if (!context) return openCode;

    Renderer renderer(*context);
    std::vector<Row> rows;
    for (Scene scene : scenes) {
        for (const Size& size : *sizes) {
            applyOverride(scene, "width", std::to_string(size.width));
            applyOverride(scene, "height", std::to_string(size.height));
            const std::optional<std::vector<Row>> group = benchConfiguration(renderer, scene, size, options);
            if (!group) return kExitInvalid;
            for (const Row& row : *group) {
                printRow(row);
                rows.push_back(row);
            }
        }
    }

    try {
        if (!options.json.empty()) writeJson(options.json, context->deviceInfo(), options, rows);
        if (!options.csv.empty()) writeCsv(options.csv, context->deviceInfo(), rows);
    } catch (const std::exception& e) {
        fmt::print(stderr, "caustica bench: error: {}\n", e.what());
        return kExitFailure;
    }
    return kExitOk;
}

const RegisterCommand registerBench(70, [](CLI::App& app) -> std::function<int()> {
    auto options = std::make_shared<BenchCliOptions>();
    CLI::App* sub = app.add_subcommand("bench", "Time the sweep's light and view passes on scenes at the paper's sizes");
    sub->add_option("scenes", options->scenes, "Scene files (default: the paper's figures, samples/fig*.scene)");
    sub->add_option("--sizes", options->sizes, "Image sizes, WxH,... (default 640x480,800x600,1024x768)");
    sub->add_option("--slices", options->slices, "Planes of the sweep (default: each scene's own)");
    sub->add_option("--runs", options->runs, "Timed runs per configuration, after the warm-up")->capture_default_str();
    sub->add_option("--warmup", options->warmup, "Untimed runs first (pipelines compile, caches fill)")->capture_default_str();
    sub->add_option("--csv", options->csv, "Write the results as CSV");
    sub->add_option("--json", options->json, "Write the results as JSON");
    sub->add_flag("--compare-general", options->compareGeneral,
                  "Also run the general pipelines (no specialization, no skipping), alternating, and print the ratio "
                  "general / specialized");
    sub->add_flag("--probe", options->probe,
                  "Also time the device's floor, a minimal kernel (an object's field and gradient and a refraction "
                  "update per pixel and plane, all planes in one dispatch), and print the sweep's ratio to it");
    sub->add_flag("--quick", options->quick, "Small sizes (96x72,160x120) and at most 64 slices, unless given");
    sub->add_option("--set", options->sets, "Override any value of every scene, PATH=VALUE (as for `caustica render`: filter=2, "
                    "camera.fov=30, ...)")->take_all();
    sub->add_option("--device", options->device, "Vulkan device: index or part of its name (see `caustica devices`)");
    return [sub, options]() { return sub->parsed() ? runBench(*options) : -1; };
});

}  // namespace

}  // namespace caustica::cli
