// `caustica gallery [SCENES or DIRS...] [--out DIR] [--width W --height H --slices N]
//  [--set PATH=VALUE]... [--shard I/N] [--thumbnail W] [--force] [--device D] [--validate] [--quiet]`
// and `caustica gallery --merge DIR... --out DIR`: renders a batch of scenes (default: every
// samples/*.scene) into DIR: images/NAME.png and .exr, thumbs/NAME.png, the manifest
// gallery.json and the page index.html. A scene whose text, settings and program are those of its
// manifest entry is up to date and skipped; a failed scene is listed with its error and the batch
// goes on. --shard renders one of N parts of the batch; --merge joins the parts' directories into
// one gallery. Exit codes: 0 every scene rendered; 2 an option, or a scene, was invalid (or the
// parts to merge overlap or miss entries); 1 a render or a file failed on the device or the disk.
// docs/gallery.md.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include <fmt/format.h>

#include <caustica/dsl/parser.hpp>
#include <caustica/image.hpp>
#include <caustica/renderer.hpp>
#include <caustica/vk/context.hpp>
#include <caustica/vk/error.hpp>

#include "command.hpp"
#include "command_common.hpp"
#include "gallery.hpp"

namespace fs = std::filesystem;

namespace caustica::cli {

namespace {

using gallery::Entry;
using gallery::Manifest;
using gallery::Shard;

struct GalleryCliOptions {
    std::vector<std::string> scenes;
    std::string out = "out/gallery";
    std::optional<int> width, height, slices;
    std::vector<std::string> sets;
    std::string shard;
    std::vector<std::string> merge;
    int thumbnailWidth = 256;
    bool force = false;
    std::string device;
    bool validate = false;
    bool quiet = false;
};

struct Item {
    std::string name, path;
};

std::string utcNow() {
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    char text[32];
    std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return text;
}

// The program as the manifests name it: its version and a hash of its executable, so that a
// rebuilt program renders again what an older one rendered.
std::string programId() {
    std::string build = "unknown";
    try {
        build = contentHash(readFileBytes("/proc/self/exe"));
    } catch (const std::exception&) {
    }
    return fmt::format("caustica {} (build {})", CAUSTICA_VERSION, build);
}

// The scenes given (directories stand for their *.scene files), or the samples; sorted by name.
// Prints why and returns nothing when two scenes share a name or nothing was found.
std::optional<std::vector<Item>> collectBatch(const std::vector<std::string>& given) {
    std::vector<std::string> paths;
    if (given.empty()) paths = sampleScenes();
    for (const std::string& arg : given) {
        std::error_code ec;
        if (!fs::is_directory(arg, ec)) {
            paths.push_back(arg);
            continue;
        }
        std::vector<std::string> found;
        for (const auto& e : fs::directory_iterator(arg, ec))
            if (e.path().extension() == ".scene") found.push_back(e.path().string());
        if (found.empty()) fmt::print(stderr, "caustica gallery: warning: no .scene files in {}\n", arg);
        std::sort(found.begin(), found.end());
        paths.insert(paths.end(), found.begin(), found.end());
    }
    std::vector<Item> items;
    std::map<std::string, std::string> byName;
    for (const std::string& path : paths) {
        const std::string name = fs::path(path).stem().string();
        if (auto [it, inserted] = byName.emplace(name, path); !inserted) {
            if (it->second == path) continue;  // the same file twice
            fmt::print(stderr, "caustica gallery: error: two scenes named '{}': {} and {}\n", name, it->second, path);
            return std::nullopt;
        }
        items.push_back({name, path});
    }
    if (items.empty()) {
        fmt::print(stderr, "caustica gallery: error: no scenes to render\n");
        return std::nullopt;
    }
    std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.name < b.name; });
    return items;
}

// "[###.....]  12/64 planes" after the batch position, redrawn in place on a terminal.
class PlaneProgress {
public:
    PlaneProgress(bool enabled, std::string prefix) : enabled_(enabled), prefix_(std::move(prefix)) {}
    ~PlaneProgress() { finish(); }
    void update(int done, int total) {
        if (!enabled_ || total <= 0) return;
        constexpr int kWidth = 20;
        const int filled = int(double(kWidth) * done / total);
        fmt::print(stderr, "\r{} [{}{}] {:>4}/{} planes", prefix_, std::string(std::size_t(filled), '#'),
                   std::string(std::size_t(kWidth - filled), '.'), done, total);
        std::fflush(stderr);
        drawn_ = true;
    }
    void finish() {
        if (drawn_) fmt::print(stderr, "\r{}\r", std::string(prefix_.size() + 40, ' '));
        drawn_ = false;
    }

private:
    bool enabled_;
    std::string prefix_;
    bool drawn_ = false;
};

// The device, opened at the first scene that needs it; its failure fails every such scene.
struct Device {
    std::unique_ptr<vk::Context> context;
    std::unique_ptr<Renderer> renderer;
    bool tried = false;
    int failureCode = kExitOk;
    std::string failure;
    std::string name;

    bool open(const GalleryCliOptions& options) {
        if (tried) return context != nullptr;
        tried = true;
        try {
            context = openContext("gallery", options.device, options.validate, options.quiet, failureCode, &failure);
            if (context) {
                renderer = std::make_unique<Renderer>(*context);
                name = context->deviceInfo().name;
            }
        } catch (const std::exception& e) {
            fmt::print(stderr, "caustica gallery: error: {}\n", e.what());
            context.reset();
            failure = e.what();
            failureCode = kExitFailure;
        }
        return context != nullptr;
    }
};

Entry failed(Entry e, int code, std::string error) {
    e.ok = false;
    e.exitCode = code;
    e.error = std::move(error);
    while (!e.error.empty() && e.error.back() == '\n') e.error.pop_back();
    return e;
}

// Renders one scene of the batch and writes its images; the entry says how it went.
Entry renderEntry(const GalleryCliOptions& options, const fs::path& out, Entry e, Device& device,
                  const std::string& prefix) {
    std::string errors;
    std::optional<Scene> loaded =
        loadSceneWithOverrides("gallery", e.file, options.width, options.height, options.slices, options.sets,
                               nullptr, &errors);
    if (!loaded) return failed(std::move(e), kExitInvalid, errors);
    const Scene& scene = *loaded;
    e.width = scene.render.width;
    e.height = scene.render.height;
    e.slices = scene.render.slices;
    if (!device.open(options)) return failed(std::move(e), device.failureCode, device.failure);
    e.device = device.name;

    RenderResult result;
    try {
        PlaneProgress bar(!options.quiet && isatty(STDERR_FILENO), prefix);
        RenderOptions renderOptions;
        renderOptions.progress = [&bar](int done, int total) { bar.update(done, total); };
        result = device.renderer->render(scene, renderOptions);
    } catch (const ResourceError& e2) {
        fmt::print(stderr, "caustica gallery: error: {}: {}\n", e.name, e2.what());
        return failed(std::move(e), kExitInvalid, e2.what());
    } catch (const std::exception& e2) {
        fmt::print(stderr, "caustica gallery: error: {}: {}\n", e.name, e2.what());
        return failed(std::move(e), kExitFailure, e2.what());
    }
    if (device.context->validationEnabled()) {
        const auto messages = device.context->validationMessages();
        device.context->clearValidationMessages();
        if (!messages.empty()) {
            std::string text = fmt::format("validation reported {} message(s):\n", messages.size());
            for (const auto& m : messages) text += "  " + m.text + "\n";
            fmt::print(stderr, "caustica gallery: error: {}: {}", e.name, text);
            return failed(std::move(e), kExitFailure, text);
        }
    }
    e.width = result.image.width;
    e.height = result.image.height;
    e.slices = result.planes;
    e.gpuMs = result.gpuTimeAvailable() ? result.gpuMs : -1.0;
    e.wallMs = result.wallMs;
    e.renderedAt = utcNow();
    e.image = fmt::format("{}/{}.png", gallery::kImageDir, e.name);
    e.exr = fmt::format("{}/{}.exr", gallery::kImageDir, e.name);
    e.thumbnail = fmt::format("{}/{}.png", gallery::kThumbnailDir, e.name);
    try {
        writeImage((out / e.image).string(), result.image);
        writeImage((out / e.exr).string(), result.image);
        writeImage((out / e.thumbnail).string(), gallery::thumbnail(result.image, options.thumbnailWidth));
    } catch (const std::exception& e2) {
        fmt::print(stderr, "caustica gallery: error: {}: {}\n", e.name, e2.what());
        return failed(std::move(e), kExitFailure, e2.what());
    }
    e.ok = true;
    e.exitCode = kExitOk;
    e.error.clear();
    return e;
}

bool filesPresent(const fs::path& dir, const Entry& e) {
    std::error_code ec;
    for (const std::string* file : e.files())
        if (file->empty() || !fs::is_regular_file(dir / *file, ec)) return false;
    return true;
}

// The files an entry names, removed (the entry left the batch).
void removeFiles(const fs::path& dir, const Entry& e) {
    std::error_code ec;
    for (const std::string* file : e.files())
        if (!file->empty()) fs::remove(dir / *file, ec);
}

void saveGallery(const fs::path& out, const Manifest& manifest) {
    gallery::writeManifest(out, manifest);
    gallery::writePage(out, manifest);
}

// The first error among an entry's messages (warnings come before it in file order).
std::string firstError(const std::string& messages) {
    std::istringstream lines(messages);
    std::string line, first;
    while (std::getline(lines, line)) {
        if (first.empty()) first = line;
        if (line.find("error") != std::string::npos) return line;
    }
    return first;
}

std::string timeText(const Entry& e) {
    return fmt::format("gpu {}, wall {:.0f} ms", e.gpuMs < 0.0 ? std::string("n/a") : fmt::format("{:.1f} ms", e.gpuMs),
                       e.wallMs);
}

// What a render depends on besides the scene's text: the program and the options.
std::string renderSettings(const GalleryCliOptions& options, const std::string& program) {
    std::string settings = fmt::format("{}\nwidth={} height={} slices={} thumbnail={} device={}\n", program,
                                       options.width ? std::to_string(*options.width) : "",
                                       options.height ? std::to_string(*options.height) : "",
                                       options.slices ? std::to_string(*options.slices) : "", options.thumbnailWidth,
                                       options.device);
    for (const std::string& s : options.sets) settings += "set " + s + "\n";
    return settings;
}

// What a scene's meshes read from their files (the models, in world space: the triangles, their
// materials and textures), so that a changed model renders again though the scene's text did not
// change. Empty where the scene has no meshes or does not load (it fails on its own then).
std::string meshContents(const std::string& path) {
    LoadResult r = loadSceneFile(path);
    if (!r.ok() || r.scene->meshes.empty()) return {};
    std::string bytes;
    auto add = [&bytes](const void* data, std::size_t size) { bytes.append(static_cast<const char*>(data), size); };
    for (const Mesh& mesh : r.scene->meshes) {
        if (!mesh.model) continue;
        const TriangleMesh& m = *mesh.model;
        bytes += "mesh " + mesh.name + "\n";
        add(m.triangles.data(), m.triangles.size() * sizeof(MeshTriangle));
        add(m.materials.data(), m.materials.size() * sizeof(MeshMaterial));
        for (const MeshTexture& t : m.textures) {
            add(&t.width, sizeof t.width);
            add(&t.height, sizeof t.height);
            add(t.rgba.data(), t.rgba.size());
        }
    }
    return contentHash(bytes);
}

// One scene of the batch: its earlier entry when that is up to date, else rendered now (or failed).
Entry galleryEntry(const GalleryCliOptions& options, const fs::path& out, const Item& item, const std::string& settings,
                   const Entry* old, Device& device, const std::string& prefix, int& rendered, int& skipped) {
    Entry e;
    e.name = item.name;
    e.file = item.path;
    std::string error;
    const bool readable = readSceneFile(item.path, e.text, error);
    e.title = gallery::sceneTitle(e.text, item.name);
    e.hash = contentHash(settings + e.text + (readable ? meshContents(item.path) : std::string()));
    if (!readable) {
        fmt::print(stderr, "caustica gallery: error: {}\n", error);
        return failed(std::move(e), kExitInvalid, error);
    }
    if (!options.force && old && old->ok && old->hash == e.hash && filesPresent(out, *old)) {
        ++skipped;
        if (!options.quiet) fmt::print("{}: up to date, skipped\n", prefix);
        Entry kept = *old;
        kept.file = item.path;
        return kept;
    }
    if (!options.quiet) {
        fmt::print("{}: rendering {}\n", prefix, item.path);
        std::fflush(stdout);
    }
    e = renderEntry(options, out, std::move(e), device, prefix);
    if (e.ok) {
        ++rendered;
        if (!options.quiet) fmt::print("{}: {}x{}, {} slices, {}\n", prefix, e.width, e.height, e.slices, timeText(e));
    }
    return e;
}

int runBatch(const GalleryCliOptions& options) {
    std::optional<Shard> shard;
    if (!options.shard.empty()) {
        std::string error;
        shard = gallery::parseShard(options.shard, error);
        if (!shard) {
            fmt::print(stderr, "caustica gallery: error: --shard {}\n", error);
            return kExitInvalid;
        }
    }
    if (options.thumbnailWidth < 1) {
        fmt::print(stderr, "caustica gallery: error: --thumbnail must be at least 1, not {}\n", options.thumbnailWidth);
        return kExitInvalid;
    }
    std::optional<std::vector<Item>> batch = collectBatch(options.scenes);
    if (!batch) return kExitInvalid;

    const fs::path out = options.out;
    Manifest previous;
    try {
        fs::create_directories(out / gallery::kImageDir);
        fs::create_directories(out / gallery::kThumbnailDir);
        if (fs::exists(out / gallery::kManifestFile)) previous = gallery::readManifest(out);
    } catch (const fs::filesystem_error& e) {
        fmt::print(stderr, "caustica gallery: error: {}\n", e.what());
        return kExitFailure;
    } catch (const std::runtime_error& e) {
        fmt::print(stderr, "caustica gallery: warning: {}; rendering everything again\n", e.what());
    }
    std::map<std::string, Entry> before;
    for (Entry& e : previous.entries) before.emplace(e.name, std::move(e));

    Manifest manifest;
    manifest.program = programId();
    manifest.shard = shard;
    for (const Item& item : *batch) manifest.batch.push_back(item.name);
    std::vector<const Item*> mine;
    for (std::size_t i = 0; i < batch->size(); ++i)
        if (!shard || shard->holds(i)) mine.push_back(&(*batch)[i]);

    const std::string settings = renderSettings(options, manifest.program);

    if (!options.quiet) {
        fmt::print("gallery: {} scene{}", mine.size(), mine.size() == 1 ? "" : "s");
        if (shard) fmt::print(" (part {} of the {} scenes of the batch)", shard->str(), batch->size());
        fmt::print(" -> {}\n", out.string());
        std::fflush(stdout);
    }

    Device device;
    int rendered = 0, skipped = 0;
    const auto started = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < mine.size(); ++i) {
        const Item& item = *mine[i];
        const std::string prefix = fmt::format("[{}/{}] {}", i + 1, mine.size(), item.name);
        const auto old = before.find(item.name);
        Entry e = galleryEntry(options, out, item, settings, old == before.end() ? nullptr : &old->second, device,
                               prefix, rendered, skipped);
        if (!e.ok && !options.quiet) fmt::print("{}: failed: {}\n", prefix, firstError(e.error));
        std::fflush(stdout);
        manifest.entries.push_back(std::move(e));
        before.erase(item.name);
        try {
            saveGallery(out, manifest);
        } catch (const std::exception& e2) {
            fmt::print(stderr, "caustica gallery: error: {}\n", e2.what());
            return kExitFailure;
        }
    }
    // Entries of an earlier batch that this one no longer holds leave the page. Their files go
    // only where the scene file itself is gone: a batch of one scene into a full gallery must not
    // delete the other renders.
    for (const auto& [name, e] : before) {
        std::error_code ec;
        const bool sceneGone = !e.file.empty() && !fs::exists(e.file, ec) && !ec;
        if (sceneGone) removeFiles(out, e);
        if (options.quiet) continue;
        if (sceneGone) fmt::print("gallery: removed {} (its scene file {} is gone)\n", name, e.file);
        else fmt::print("gallery: {} left the page (not in this batch); its images stay in {}\n", name, out.string());
    }
    try {
        saveGallery(out, manifest);  // also when this part of the batch holds no scene
    } catch (const std::exception& e) {
        fmt::print(stderr, "caustica gallery: error: {}\n", e.what());
        return kExitFailure;
    }

    const std::size_t failures =
        std::size_t(std::count_if(manifest.entries.begin(), manifest.entries.end(), [](const Entry& e) { return !e.ok; }));
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    if (!options.quiet)
        fmt::print("gallery: {} rendered, {} up to date, {} failed in {:.1f} s; wrote {}\n", rendered, skipped, failures,
                   seconds, (out / gallery::kPageFile).string());
    std::fflush(stdout);
    return gallery::exitCodeOf(manifest.entries);
}

// --merge: the parts' manifests checked against each other, their files copied, one page.
int runMerge(const GalleryCliOptions& options) {
    if (!options.scenes.empty() || !options.shard.empty() || options.width || options.height || options.slices ||
        !options.sets.empty() || options.force) {
        fmt::print(stderr, "caustica gallery: error: --merge takes only the parts' directories and --out\n");
        return kExitInvalid;
    }
    std::vector<Manifest> parts;
    for (const std::string& dir : options.merge) {
        try {
            parts.push_back(gallery::readManifest(dir));
        } catch (const std::runtime_error& e) {
            fmt::print(stderr, "caustica gallery: error: {}\n", e.what());
            return kExitInvalid;
        }
    }

    std::vector<std::string> problems;
    // The shards: one count, each part once.
    std::map<int, std::size_t> shardPart;
    std::optional<int> count;
    for (std::size_t p = 0; p < parts.size(); ++p) {
        if (!parts[p].shard) continue;
        const Shard& s = *parts[p].shard;
        if (count && *count != s.count)
            problems.push_back(fmt::format("{} is part {} but another part is of {} parts", options.merge[p], s.str(), *count));
        count = count.value_or(s.count);
        if (auto [it, inserted] = shardPart.emplace(s.index, p); !inserted)
            problems.push_back(fmt::format("part {} given twice: {} and {}", s.str(), options.merge[it->second], options.merge[p]));
        if (parts[p].batch != parts[shardPart.begin()->second].batch)
            problems.push_back(fmt::format("{} comes from another batch than {}", options.merge[p],
                                           options.merge[shardPart.begin()->second]));
    }
    if (count)
        for (int i = 1; i <= *count; ++i)
            if (!shardPart.count(i)) problems.push_back(fmt::format("part {}/{} is missing", i, *count));

    // The entries: each scene of the batches in exactly one part.
    std::set<std::string> batch;
    for (const Manifest& m : parts) batch.insert(m.batch.begin(), m.batch.end());
    std::map<std::string, std::size_t> owner;
    for (std::size_t p = 0; p < parts.size(); ++p)
        for (const Entry& e : parts[p].entries)
            if (auto [it, inserted] = owner.emplace(e.name, p); !inserted)
                problems.push_back(fmt::format("overlapping entry '{}': in {} and in {}", e.name,
                                               options.merge[it->second], options.merge[p]));
    for (const std::string& name : batch)
        if (!owner.count(name)) problems.push_back(fmt::format("missing entry '{}': in no part", name));
    if (!problems.empty()) {
        for (const std::string& p : problems) fmt::print(stderr, "caustica gallery: error: {}\n", p);
        return kExitInvalid;
    }

    const fs::path out = options.out;
    Manifest merged;
    merged.batch.assign(batch.begin(), batch.end());
    merged.program = parts.front().program;
    for (const Manifest& m : parts)
        if (m.program != merged.program)
            fmt::print(stderr, "caustica gallery: warning: the parts were rendered by different programs ({} and {})\n",
                       merged.program, m.program);
    try {
        fs::create_directories(out / gallery::kImageDir);
        fs::create_directories(out / gallery::kThumbnailDir);
        for (const std::string& name : merged.batch) {
            const std::size_t p = owner.at(name);
            const Entry* entry = nullptr;
            for (const Entry& e : parts[p].entries)
                if (e.name == name) entry = &e;
            if (entry->ok)
                for (const std::string* file : entry->files()) {
                    const fs::path from = fs::path(options.merge[p]) / *file, to = out / *file;
                    std::error_code ec;
                    if (fs::exists(to, ec) && fs::equivalent(from, to, ec)) continue;
                    fs::copy_file(from, to, fs::copy_options::overwrite_existing);
                }
            merged.entries.push_back(*entry);
        }
        saveGallery(out, merged);
    } catch (const std::exception& e) {
        fmt::print(stderr, "caustica gallery: error: {}\n", e.what());
        return kExitFailure;
    }
    const std::size_t failures =
        std::size_t(std::count_if(merged.entries.begin(), merged.entries.end(), [](const Entry& e) { return !e.ok; }));
    if (!options.quiet)
        fmt::print("gallery: merged {} part{}: {} scenes, {} failed; wrote {}\n", parts.size(),
                   parts.size() == 1 ? "" : "s", merged.entries.size(), failures, (out / gallery::kPageFile).string());
    std::fflush(stdout);
    return gallery::exitCodeOf(merged.entries);
}

int runGallery(const GalleryCliOptions& options) {
    return options.merge.empty() ? runBatch(options) : runMerge(options);
}

const RegisterCommand registerGallery(35, [](CLI::App& app) -> std::function<int()> {
    auto options = std::make_shared<GalleryCliOptions>();
    CLI::App* sub = app.add_subcommand(
        "gallery", "Render a batch of scenes into a web page of thumbnails (one machine, one shard, or a merge)");
    sub->footer(
        "Writes DIR/images/NAME.png and .exr, DIR/thumbs/NAME.png, DIR/gallery.json (the manifest) and\n"
        "DIR/index.html. Scenes whose text, options and program are unchanged since the last run are\n"
        "skipped. A failed scene is listed on the page with its error; the exit status is 2 when a scene\n"
        "or an option was invalid, 1 when a render or a file failed. See docs/gallery.md.");
    sub->add_option("scenes", options->scenes, "Scene files or directories of them (default samples/*.scene)");
    sub->add_option("--out", options->out, "The gallery's directory (default out/gallery)");
    sub->add_option("--width", options->width, "Image width in pixels (overrides the scenes)");
    sub->add_option("--height", options->height, "Image height in pixels (overrides the scenes)");
    sub->add_option("--slices", options->slices, "Number of planes of the sweep (overrides the scenes)");
    sub->add_option("--set", options->sets,
                    "Override any scene value, PATH=VALUE, as for `caustica render` (docs/scene-language.md, "
                    "\"Overrides\")")
        ->take_all();
    sub->add_option("--shard", options->shard,
                    "Render part I of N of the batch (I from 1 to N): the scenes whose position, sorted by name "
                    "and counted from 0, is I-1 modulo N");
    sub->add_option("--merge", options->merge,
                    "Join the galleries of the parts (directories written with --shard) into --out")
        ->take_all();
    sub->add_option("--thumbnail", options->thumbnailWidth, "Thumbnail width in pixels (default 256)");
    sub->add_flag("--force", options->force, "Render every scene, up to date or not");
    sub->add_option("--device", options->device, "Vulkan device: index or part of its name (see `caustica devices`)");
    sub->add_flag("--validate", options->validate,
                  "Run with the Vulkan validation layer; any message fails that scene (also CAUSTICA_VALIDATE=1)");
    sub->add_flag("-q,--quiet", options->quiet, "Print nothing but errors");
    return [sub, options]() { return sub->parsed() ? runGallery(*options) : -1; };
});

}  // namespace

}  // namespace caustica::cli
