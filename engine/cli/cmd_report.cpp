// `caustica report [SCENES...] [--out DIR] [--quick] [--width W --height H] [--sizes LIST]
//  [--slices LIST] [--spp LIST] [--auto-errors LIST] [--device D] [--validate] [--quiet]`:
// measures the plane sweep against the reference. For each scene (default: the paper's figures, samples/fig*.scene) the
// sweep runs over the grid of sizes x slices, the reference runs at the largest size at the
// given sample counts, and each is compared with the converged reference of its size (the
// highest spp, seed 1; cached in DIR/cache by scene content, size, spp and seed) over the pixels
// the reference covers (docs/reference.md). The reference's series uses other seeds, so that it
// is never compared with itself. Writes DIR/report.csv, DIR/<scene>-error-time.png (gnuplot),
// DIR/<scene>-images.png (sweep at its best setting | converged reference | difference x4) and
// DIR/README.md. Exit codes: 0 written; 2 a scene or an option is invalid; 1 the device or a file
// failed, or validation reported anything.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include <fmt/format.h>

#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/image.hpp>
#include <caustica/metrics.hpp>
#include <caustica/quality.hpp>
#include <caustica/reference.hpp>
#include <caustica/renderer.hpp>
#include <caustica/vk/context.hpp>

#include "command.hpp"
#include "command_common.hpp"
#include "report_analysis.hpp"

namespace fs = std::filesystem;

namespace caustica::cli {

namespace {

using report::Row;

struct Size {
    int width = 0, height = 0;
    std::string str() const { return fmt::format("{}x{}", width, height); }
};

struct ReportCliOptions {
    std::vector<std::string> scenes;
    std::string out = "docs/report";
    bool quick = false;
    std::optional<int> width, height;
    std::vector<std::string> sizes;
    std::vector<int> slices;
    std::vector<int> spp;
    std::vector<double> autoErrors;
    std::string device;
    bool validate = false;
    bool quiet = false;
};

struct Settings {
    std::vector<Size> sizes;  // largest first
    std::vector<int> slices;  // increasing
    std::vector<int> spp;     // increasing; the last is the converged reference
    std::vector<double> autoErrors;  // targets of quality auto at the largest size, decreasing
};

constexpr std::uint64_t kConvergedSeed = 1;

std::optional<Size> parseSize(const std::string& text) {
    const auto x = text.find('x');
    if (x == std::string::npos) return std::nullopt;
    try {
        std::size_t a = 0, b = 0;
        const int w = std::stoi(text.substr(0, x), &a);
        const int h = std::stoi(text.substr(x + 1), &b);
        if (a != x || b != text.size() - x - 1 || w <= 0 || h <= 0) return std::nullopt;
        return Size{w, h};
    } catch (const std::exception&) {
        return std::nullopt;
    }
}

std::string cpuModel() {
    std::ifstream in("/proc/cpuinfo");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("model name", 0) == 0) {
            const auto colon = line.find(':');
            if (colon != std::string::npos) return line.substr(line.find_first_not_of(" \t", colon + 1));
        }
    return "unknown CPU";
}

std::string loadAverage() {
    std::ifstream in("/proc/loadavg");
    double a = 0, b = 0, c = 0;
    if (in >> a >> b >> c) return fmt::format("{:.1f} / {:.1f} / {:.1f}", a, b, c);
    return "unknown";
}

std::string shellQuoted(const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

// The converged reference of one size: from the cache, or rendered and cached.
struct Converged {
    ImageRGBA image, coverage;
    double seconds = 0.0;
    bool cached = false;
};

Converged convergedReference(ReferenceRenderer& reference, const Scene& scene, const std::string& hash, Size size,
                             int spp, const fs::path& cacheDir) {
    const std::string stem =
        fmt::format("{}-{}-{}spp-seed{}-v{}", hash, size.str(), spp, kConvergedSeed, kReferenceVersion);
    const fs::path imagePath = cacheDir / (stem + ".exr");
    const fs::path coveragePath = cacheDir / (stem + "-coverage.exr");
    const fs::path metaPath = cacheDir / (stem + ".txt");
    Converged c;
    if (fs::exists(imagePath) && fs::exists(coveragePath) && fs::exists(metaPath)) {
        try {
            c.image = readImage(imagePath.string());
            c.coverage = readImage(coveragePath.string());
            std::ifstream meta(metaPath);
            std::string key;
            while (meta >> key)
                if (key == "seconds") meta >> c.seconds;
            if (c.image.width == size.width && c.image.height == size.height &&
                c.coverage.width == size.width && c.coverage.height == size.height) {
                c.cached = true;
                return c;
            }
        } catch (const std::exception&) {
        }
    }
    ReferenceOptions options;
    options.spp = spp;
    options.seed = kConvergedSeed;
    options.width = size.width;
    options.height = size.height;
    c.image = reference.render(scene, options);
    c.coverage = reference.lastCoverage();
    c.seconds = reference.lastStats().seconds;
    fs::create_directories(cacheDir);
    writeImage(imagePath.string(), c.image);
    writeImage(coveragePath.string(), c.coverage);
    std::ofstream meta(metaPath);
    meta << "seconds " << c.seconds << "\nspp " << spp << "\nseed " << kConvergedSeed << "\n";
    return c;
}

void measure(Row& row, const ImageRGBA& image, const Converged& converged) {
    const ImageMetrics m = compareImages(image, converged.image, &converged.coverage);
    row.measured = true;
    row.rmse = m.rmse;
    row.psnr = m.psnr;
    row.meanRelError = m.meanRelError;
    row.ssim = m.ssim;
}

// Sweep | converged reference | difference x4 (black where the reference does not cover).
ImageRGBA sideBySide(const ImageRGBA& sweep, const Converged& converged) {
    constexpr int kGap = 2;
    const int w = sweep.width, h = sweep.height;
    ImageRGBA difference = differenceImage(sweep, converged.image, 4.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if (converged.coverage.at(x, y)[0] <= 0.5f)
                for (int c = 0; c < 3; ++c) difference.at(x, y)[c] = 0.0f;
    ImageRGBA out(3 * w + 2 * kGap, h);
    for (std::size_t i = 3; i < out.pixels.size(); i += 4) out.pixels[i] = 1.0f;
    const ImageRGBA* panels[3] = {&sweep, &converged.image, &difference};
    for (int p = 0; p < 3; ++p)
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int c = 0; c < 4; ++c) out.at(p * (w + kGap) + x, y)[c] = panels[p]->at(x, y)[c];
    return out;
}

bool gnuplotAvailable() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

// Error (RMSE) against wall time, log-log: the reference's series, and the sweep at every size.
bool writePlot(const fs::path& png, const std::string& scene, const std::vector<Row>& rows, const Settings& settings,
               const fs::path& workDir) {
    fs::create_directories(workDir);
    std::vector<std::string> plots;
    {
        std::ofstream ref(workDir / "reference.dat");
        for (const Row& r : rows)
            if (r.scene == scene && r.method == "reference" && r.measured && r.rmse > 0)
                ref << r.wallMs / 1000.0 << " " << r.rmse << " " << r.spp << "\n";
        plots.push_back(fmt::format("{0} using 1:2 with linespoints lw 2 pt 7 title 'reference {1} (labels: spp)', "
                                    "{0} using 1:2:(sprintf('%d',$3)) with labels offset 0,0.9 notitle",
                                    shellQuoted((workDir / "reference.dat").string()), settings.sizes[0].str()));
    }
    for (const Size& size : settings.sizes) {
        const fs::path dat = workDir / ("sweep-" + size.str() + ".dat");
        std::ofstream out(dat);
        for (const Row& r : rows)
            if (r.scene == scene && r.method == "sweep" && r.width == size.width && r.height == size.height &&
                r.measured && r.rmse > 0)
                out << r.wallMs / 1000.0 << " " << r.rmse << " " << r.slices << "\n";
        plots.push_back(fmt::format("{0} using 1:2 with linespoints lw 2 pt 5 title 'sweep {1} (labels: slices)', "
                                    "{0} using 1:2:(sprintf('%d',$3)) with labels offset 0,-0.9 notitle",
                                    shellQuoted(dat.string()), size.str()));
    }
    {
        const fs::path dat = workDir / "auto.dat";
        std::ofstream out(dat);
        bool any = false;
        for (const Row& r : rows)
            if (r.scene == scene && r.method == "auto" && r.measured && r.rmse > 0) {
                out << r.wallMs / 1000.0 << " " << r.rmse << " " << r.targetError << "\n";
                any = true;
            }
        if (any)
            plots.push_back(fmt::format("{0} using 1:2 with linespoints lw 2 pt 9 title 'quality auto {1}, calibration "
                                        "included (labels: target error)', "
                                        "{0} using 1:2:(sprintf('%g',$3)) with labels offset 0,0.9 notitle",
                                        shellQuoted(dat.string()), settings.sizes[0].str()));
    }
    const fs::path script = workDir / "plot.gp";
    {
        std::ofstream gp(script);
        gp << "set terminal pngcairo size 800,520 noenhanced font ',10'\n";
        gp << "set output " << shellQuoted(png.string()) << "\n";
        gp << "set logscale xy\nset grid xtics ytics mxtics mytics\nset key outside bottom center horizontal\n";
        gp << "set xlabel 'wall time (s)'\n";
        gp << "set ylabel 'RMSE against the converged reference of the same size'\n";
        gp << "set title " << shellQuoted(scene + ": error against run time") << "\n";
        gp << "plot ";
        for (std::size_t i = 0; i < plots.size(); ++i) gp << (i ? ", \\\n     " : "") << plots[i];
        gp << "\n";
    }
    const std::string command = "gnuplot " + shellQuoted(script.string()) + " 2>&1";
    return std::system(command.c_str()) == 0;
}

std::string fmtSeconds(double s) {
    if (s < 1.0) return fmt::format("{:.0f} ms", s * 1000.0);
    if (s < 100.0) return fmt::format("{:.1f} s", s);
    return fmt::format("{:.0f} s", s);
}

// The last row that `matches`, or null.
template <class Match>
const Row* lastRow(const std::vector<Row>& rows, Match matches) {
    const Row* found = nullptr;
    for (const Row& r : rows)
        if (matches(r)) found = &r;
    return found;
}

std::string summaryIntro(const std::string& device, const std::string& machine) {
    std::string md;
    md += "# Report: the plane sweep against the reference\n\n";
    md += "Made by `caustica report` (see the end of this page for the command and the settings). Errors are "
          "measured against the converged reference of the same size, only over the pixels the reference covers "
          "(its coverage image: the reference leaves out the lights' highlight on a second inner face of "
          "glass, [docs/reference.md](../reference.md)). Times are wall times of the render calls. Data: "
          "[report.csv](report.csv).\n\n";
    md += fmt::format("Device: {}. Machine: {}.\n\n", device, machine);
    return md;
}

// When the reference reaches the error of the sweep's point `sweep`, and how much faster the
// sweep is there ("–" for both when the reference's curve does not tell).
struct EqualError {
    std::string referenceTime = "–", speedup = "–";
};

EqualError atEqualError(const std::vector<report::Point>& reference, const report::Point& sweep) {
    EqualError out;
    const report::TimeToError t = report::timeToReach(reference, sweep.error);
    if (t.kind == report::TimeToError::Kind::Unknown) return out;
    out.referenceTime = fmtSeconds(t.seconds);
    std::string mark;
    if (t.kind == report::TimeToError::Kind::AtOrBeforeFirst) {
        out.referenceTime = "≤ " + out.referenceTime;
        mark = " (at most)";
    } else if (t.kind == report::TimeToError::Kind::Extrapolated) {
        out.referenceTime = "≈ " + out.referenceTime + " (extrapolated)";
        mark = " (extrapolated)";
    }
    out.speedup = fmt::format("{:.2g}×{}", t.seconds / sweep.seconds, mark);
    return out;
}

// One scene's line of the summary table, from its measured rows at the largest size.
std::string summaryLine(const std::vector<Row>& rows, const std::string& scene, Size main,
                        const std::string& convergedText) {
    std::vector<report::Point> sweep, reference;
    std::vector<int> sweepSlices;
    for (const Row& r : rows) {
        if (r.scene != scene || !r.measured || r.width != main.width || r.height != main.height) continue;
        if (r.method == "sweep") sweep.push_back({r.wallMs / 1000.0, r.rmse}), sweepSlices.push_back(r.slices);
        if (r.method == "reference") reference.push_back({r.wallMs / 1000.0, r.rmse});
    }
    const auto best = report::bestPoint(sweep);
    if (!best) return fmt::format("| {} | – | – | – | – | {} |\n", scene, convergedText);
    const report::Point& b = sweep[best->best];
    const report::Point& f = sweep[best->fastest];
    const EqualError equal = atEqualError(reference, f);
    return fmt::format("| {} | {:.4g} ({}) | {} ({}) | {} | {} | {} |\n", scene, b.error, sweepSlices[best->best],
                       fmtSeconds(f.seconds), sweepSlices[best->fastest], equal.referenceTime, equal.speedup,
                       convergedText);
}

std::string summaryTable(const std::vector<Row>& rows, const std::vector<std::string>& scenes, const Settings& settings,
                         const std::map<std::string, double>& convergedSeconds) {
    const Size main = settings.sizes[0];
    std::string md = fmt::format("## Summary ({})\n\n", main.str());
    md += "| scene | sweep best RMSE (slices) | sweep reaches it at (slices) | reference reaches that RMSE at | "
          "speed-up at equal error | converged reference |\n";
    md += "|---|---|---|---|---|---|\n";
    for (const std::string& scene : scenes) {
        const auto c = convergedSeconds.find(scene);
        const std::string convergedText = fmt::format(
            "{} spp, {}", settings.spp.back(), c != convergedSeconds.end() ? fmtSeconds(c->second) : "?");
        md += summaryLine(rows, scene, main, convergedText);
    }
    md += "\n\"Reaches it at\": the fastest setting whose RMSE is within 5 % of the best. The reference's time is "
          "its RMSE-against-time curve (the spp series, seeds other than the converged image's) interpolated "
          "linearly in log-log; \"≤\" means its cheapest run is already as good, \"extrapolated\" means the "
          "sweep's error is below every point of the series and the curve was extended with its fitted slope "
          "(or error ∝ time^-1/2 when it does not fall). The series' errors include the converged reference's "
          "own noise, so the lowest points flatten; the sweep's error includes that noise too.\n\n";
    return md;
}

// Two lines of the slices table for one scene and size: the errors with their log-log slope, and
// the wall times below them.
std::string slicesLines(const std::vector<Row>& rows, const std::string& scene, Size size,
                        const std::vector<int>& slices) {
    std::string errors = fmt::format("| {} | {} |", scene, size.str());
    std::string times = "| | |";
    std::vector<double> xs, es;
    for (int s : slices) {
        const Row* found = lastRow(rows, [&](const Row& r) {
            return r.scene == scene && r.method == "sweep" && r.width == size.width && r.height == size.height &&
                   r.slices == s && r.measured;
        });
        if (found) {
            errors += fmt::format(" {:.4g} |", found->rmse);
            times += fmt::format(" {} |", fmtSeconds(found->wallMs / 1000.0));
            xs.push_back(s), es.push_back(found->rmse);
        } else {
            errors += " – |";
            times += " |";
        }
    }
    const double slope = report::logLogSlope(xs, es);
    errors += std::isfinite(slope) ? fmt::format(" {:.2f} |", slope) : std::string(" – |");
    return errors + "\n" + times + " |\n";
}

std::string slicesTable(const std::vector<Row>& rows, const std::vector<std::string>& scenes,
                        const Settings& settings) {
    std::string md = "## Error with slices (RMSE; wall time below)\n\n";
    md += "| scene | size |";
    for (int s : settings.slices) md += fmt::format(" {} |", s);
    md += " log-log slope |\n|---|---|";
    for (std::size_t i = 0; i < settings.slices.size(); ++i) md += "---|";
    md += "---|\n";
    for (const std::string& scene : scenes)
        for (const Size& size : settings.sizes) md += slicesLines(rows, scene, size, settings.slices);
    md += "\nThe slope is that of log(RMSE) against log(slices): 0 means more slices no longer help (the error "
          "left is the sweep's approximation, or the reference's noise).\n\n";
    return md;
}

std::string referenceSeriesTable(const std::vector<Row>& rows, const std::vector<std::string>& scenes,
                                 const Settings& settings) {
    std::string md = fmt::format("## Reference series ({}, RMSE against the {}-spp image)\n\n",
                                 settings.sizes[0].str(), settings.spp.back());
    md += "| scene |";
    for (std::size_t i = 0; i + 1 < settings.spp.size(); ++i) md += fmt::format(" {} spp |", settings.spp[i]);
    md += "\n|---|";
    for (std::size_t i = 0; i + 1 < settings.spp.size(); ++i) md += "---|";
    md += "\n";
    for (const std::string& scene : scenes) {
        md += "| " + scene + " |";
        for (std::size_t i = 0; i + 1 < settings.spp.size(); ++i) {
            const Row* found = lastRow(rows, [&](const Row& r) {
                return r.scene == scene && r.method == "reference" && r.spp == settings.spp[i] && r.measured;
            });
            md += found ? fmt::format(" {:.4g} ({}) |", found->rmse, fmtSeconds(found->wallMs / 1000.0))
                        : std::string(" – |");
        }
        md += "\n";
    }
    return md;
}

// quality auto at the largest size: what the chooser took for each target and what it gave.
std::string qualityAutoTable(const std::vector<Row>& rows, const std::vector<std::string>& scenes,
                             const Settings& settings) {
    if (settings.autoErrors.empty()) return "";
    const Size main = settings.sizes.front();
    std::string md = fmt::format("## quality auto ({})\n\n", main.str());
    md += "| scene | target error | chosen: slices, light_scale | time, calibration included | RMSE | mean relative "
          "error |\n|---|---|---|---|---|---|\n";
    for (const std::string& scene : scenes)
        for (const Row& r : rows)
            if (r.scene == scene && r.method == "auto" && r.measured)
                md += fmt::format("| {} | {:g} | {}, {:.3g} | {} | {:.4g} | {:.4g} |\n", scene, r.targetError, r.slices,
                                  r.lightScale, fmtSeconds(r.wallMs / 1000.0), r.rmse, r.meanRelError);
    md += "\n`caustica render --error E` ([docs/quality.md](../quality.md)): the target is the mean relative error "
          "against the converged sweep, estimated from three calibration renders; the columns measure against the "
          "converged reference, so they also hold what the sweep approximates at every setting. The time is the "
          "whole choice: the calibration renders and the chosen one (which is one of them where the target allows). "
          "The plots show these points beside the fixed settings.\n\n";
    return md;
}

std::string plotsAndImages(const std::vector<std::string>& scenes, bool plots) {
    std::string md = "\n## Plots and images\n\n";
    for (const std::string& scene : scenes) {
        md += "### " + scene + "\n\n";
        if (plots) md += fmt::format("![{0}: RMSE against wall time]({0}-error-time.png)\n\n", scene);
        md += fmt::format("![{0}: sweep at its best setting, converged reference, difference x4]({0}-images.png)\n\n",
                          scene);
        md += "Left: the sweep at its best setting; middle: the converged reference; right: |difference| × 4 "
              "(black where the reference does not cover the pixel).\n\n";
    }
    return md;
}

// README.md up to "How this was made".
std::string summary(const std::vector<Row>& rows, const std::vector<std::string>& scenes, const Settings& settings,
                    const std::string& device, const std::string& machine, bool plots,
                    const std::map<std::string, double>& convergedSeconds) {
    return summaryIntro(device, machine) + summaryTable(rows, scenes, settings, convergedSeconds) +
           slicesTable(rows, scenes, settings) + qualityAutoTable(rows, scenes, settings) +
           referenceSeriesTable(rows, scenes, settings) +
           plotsAndImages(scenes, plots);
}

// Settings ----------------------------------------------------------------------------------

Settings defaultSettings(bool quick) {
    Settings settings;
    if (quick) {
        settings.sizes = {{48, 36}, {24, 18}};
        settings.slices = {8, 16, 32};
        settings.spp = {4, 16, 64};
        settings.autoErrors = {0.04, 0.02};
    } else {
        settings.sizes = {{320, 240}, {160, 120}, {80, 60}};
        settings.slices = {32, 64, 128, 256, 512, 1024};
        settings.spp = {4, 16, 64, 256, 1024};
        settings.autoErrors = {0.04, 0.02, 0.01};
    }
    return settings;
}

// --width and --height: that size, and its half (and quarter, unless --quick) while at least 8x8.
std::optional<std::vector<Size>> sizesFromWidthHeight(const ReportCliOptions& options) {
    if (options.width.has_value() != options.height.has_value()) {
        fmt::print(stderr, "caustica report: error: --width and --height go together\n");
        return std::nullopt;
    }
    const int w = *options.width, h = *options.height;
    if (w <= 0 || h <= 0 || w > kMaxImageSize || h > kMaxImageSize) {
        fmt::print(stderr, "caustica report: error: --width {} --height {}: each must be from 1 to {}\n", w, h,
                   kMaxImageSize);
        return std::nullopt;
    }
    std::vector<Size> sizes = {{w, h}};
    for (int d : options.quick ? std::vector<int>{2} : std::vector<int>{2, 4})
        if (w / d >= 8 && h / d >= 8) sizes.push_back({w / d, h / d});
    return sizes;
}

std::optional<std::vector<Size>> parseSizes(const std::vector<std::string>& texts) {
    std::vector<Size> sizes;
    for (const std::string& s : texts) {
        const auto size = parseSize(s);
        if (!size) {
            fmt::print(stderr, "caustica report: error: size '{}' is not WxH\n", s);
            return std::nullopt;
        }
        if (size->width > kMaxImageSize || size->height > kMaxImageSize) {
            fmt::print(stderr, "caustica report: error: size '{}': width and height must be at most {}\n", s,
                       kMaxImageSize);
            return std::nullopt;
        }
        sizes.push_back(*size);
    }
    return sizes;
}

// Sizes largest first; slices and spp increasing, each once.
void orderSettings(Settings& settings) {
    std::stable_sort(settings.sizes.begin(), settings.sizes.end(), [](const Size& a, const Size& b) {
        return std::int64_t(a.width) * a.height > std::int64_t(b.width) * b.height;
    });
    std::sort(settings.slices.begin(), settings.slices.end());
    settings.slices.erase(std::unique(settings.slices.begin(), settings.slices.end()), settings.slices.end());
    std::sort(settings.spp.begin(), settings.spp.end());
    settings.spp.erase(std::unique(settings.spp.begin(), settings.spp.end()), settings.spp.end());
    std::sort(settings.autoErrors.rbegin(), settings.autoErrors.rend());
    settings.autoErrors.erase(std::unique(settings.autoErrors.begin(), settings.autoErrors.end()),
                              settings.autoErrors.end());
}

// The defaults with the options over them; prints why and returns nothing when an option is invalid.
std::optional<Settings> chooseSettings(const ReportCliOptions& options) {
    Settings settings = defaultSettings(options.quick);
    if (options.width || options.height) {
        auto sizes = sizesFromWidthHeight(options);
        if (!sizes) return std::nullopt;
        settings.sizes = std::move(*sizes);
    }
    if (!options.sizes.empty()) {
        auto sizes = parseSizes(options.sizes);
        if (!sizes) return std::nullopt;
        settings.sizes = std::move(*sizes);
    }
    if (!options.slices.empty()) settings.slices = options.slices;
    if (!options.spp.empty()) settings.spp = options.spp;
    if (!options.autoErrors.empty()) settings.autoErrors = options.autoErrors;
    for (double e : settings.autoErrors)
        if (!(e > 0.0 && e <= kMaxTargetError))
            return fmt::print(stderr, "caustica report: error: --auto-errors {}: a target error must be in (0, {}]\n", e,
                              kMaxTargetError),
                   std::nullopt;
    for (int v : settings.slices)
        if (v <= 0 || v > kMaxSlices)
            return fmt::print(stderr, "caustica report: error: --slices {}: slices must be from 1 to {}\n", v,
                              kMaxSlices),
                   std::nullopt;
    for (int v : settings.spp)
        if (v <= 0) return fmt::print(stderr, "caustica report: error: spp must be positive\n"), std::nullopt;
    orderSettings(settings);
    return settings;
}

// Scenes ------------------------------------------------------------------------------------

struct Input {
    std::string path, name, hash;
    Scene scene;
};

// The scenes given, or else the paper's figures, samples/fig*.scene (here or in the source tree), sorted.
std::vector<std::string> scenePaths(const std::vector<std::string>& given) {
    return given.empty() ? paperSampleScenes() : given;
}

// Loads every scene (printing its diagnostics) with its name and content hash; returns kExitOk or
// the code to exit with.
int loadInputs(const std::vector<std::string>& paths, std::vector<Input>& inputs) {
    for (const std::string& path : paths) {
        LoadResult loaded = loadSceneFile(path);
        for (const auto& d : loaded.diagnostics) fmt::print(stderr, "{}\n", d.str());
        if (!loaded.ok()) return kExitInvalid;
        Input in;
        in.path = path;
        in.scene = std::move(*loaded.scene);
        in.name = in.scene.name.empty() ? fs::path(path).stem().string() : in.scene.name;
        try {
            in.hash = contentHash(readFileBytes(path));
        } catch (const std::exception& e) {
            fmt::print(stderr, "caustica report: error: {}\n", e.what());
            return kExitFailure;
        }
        inputs.push_back(std::move(in));
    }
    return kExitOk;
}

// Measuring ---------------------------------------------------------------------------------

// The scene at `size`, with `slices` when given.
Scene sized(const Scene& scene, Size size, std::optional<int> slices) {
    Scene s = scene;
    applyOverride(s, "width", std::to_string(size.width));
    applyOverride(s, "height", std::to_string(size.height));
    if (slices) applyOverride(s, "slices", std::to_string(*slices));
    return s;
}

// What the measurements gather, scene after scene.
struct Measurements {
    std::vector<Row> rows;
    std::vector<std::string> sceneNames;
    std::map<std::string, double> convergedSeconds;  // of the largest size, by scene name
};

// Measures one scene after the other into `out`, printing each measurement unless `quiet`.
struct Measurer {
    const Settings& settings;
    const std::string& device;  // the device's name, in every row
    bool quiet;
    const fs::path& outDir;
    Renderer& sweep;
    ReferenceRenderer& reference;
    Measurements& out;

    Row row(const Input& in, const char* method, Size size) const {
        Row r;
        r.scene = in.name, r.method = method, r.width = size.width, r.height = size.height, r.device = device;
        return r;
    }

    void scene(const Input& in) {
        out.sceneNames.push_back(in.name);
        const std::vector<Converged> converged = convergedReferences(in);
        referenceSeries(in, converged.front());
        const ImageRGBA best = sweepGrid(in, converged);
        qualityAuto(in, converged.front());
        if (best.width > 0)
            writeImage((outDir / (in.name + "-images.png")).string(), sideBySide(best, converged.front()));
        // Keep what is measured so far.
        report::writeCsv((outDir / "report.csv").string(), out.rows);
    }

    // The converged references, one per size.
    std::vector<Converged> convergedReferences(const Input& in) {
        const int spp = settings.spp.back();
        std::vector<Converged> converged;
        for (std::size_t k = 0; k < settings.sizes.size(); ++k) {
            const Size size = settings.sizes[k];
            converged.push_back(convergedReference(reference, sized(in.scene, size, std::nullopt), in.hash, size, spp,
                                                   outDir / "cache"));
            const Converged& c = converged.back();
            if (!quiet)
                fmt::print("{} reference {} {} spp: {} ({})\n", in.name, size.str(), spp, fmtSeconds(c.seconds),
                           c.cached ? "cached" : "rendered, cached");
            Row r = row(in, "reference", size);
            r.spp = spp, r.wallMs = c.seconds * 1000.0;
            out.rows.push_back(r);
            if (k == 0) out.convergedSeconds[in.name] = c.seconds;
            std::fflush(stdout);
        }
        return converged;
    }

    // The reference's series at the largest size, after an untimed pass that builds its pipelines.
    void referenceSeries(const Input& in, const Converged& converged) {
        const Size main = settings.sizes.front();
        const Scene mainScene = sized(in.scene, main, std::nullopt);
        if (settings.spp.size() > 1) {
            ReferenceOptions warm;
            warm.spp = 1;
            warm.width = settings.sizes.back().width, warm.height = settings.sizes.back().height;
            (void)reference.render(sized(in.scene, settings.sizes.back(), std::nullopt), warm);
        }
        for (std::size_t i = 0; i + 1 < settings.spp.size(); ++i) {
            ReferenceOptions ro;
            ro.spp = settings.spp[i];
            ro.seed = kConvergedSeed + 1 + i;
            ro.width = main.width, ro.height = main.height;
            const ImageRGBA image = reference.render(mainScene, ro);
            Row r = row(in, "reference", main);
            r.spp = settings.spp[i];
            r.wallMs = reference.lastStats().seconds * 1000.0;
            measure(r, image, converged);
            if (!quiet)
                fmt::print("{} reference {} {} spp: {} rmse {:.4g}\n", in.name, main.str(), r.spp,
                           fmtSeconds(r.wallMs / 1000.0), r.rmse);
            std::fflush(stdout);
            out.rows.push_back(r);
        }
    }

    // The sweep over sizes x slices, after an untimed render that builds its pipelines. Returns
    // its image of least error at the largest size (empty when none is finite).
    ImageRGBA sweepGrid(const Input& in, const std::vector<Converged>& converged) {
        (void)sweep.render(sized(in.scene, settings.sizes.back(), settings.slices.front()));
        ImageRGBA bestImage;
        double bestError = std::numeric_limits<double>::infinity();
        for (std::size_t k = 0; k < settings.sizes.size(); ++k) {
            const Size size = settings.sizes[k];
            for (int slices : settings.slices) {
                const RenderResult result = sweep.render(sized(in.scene, size, slices));
                Row r = row(in, "sweep", size);
                r.slices = slices;
                r.gpuMs = result.gpuTimeAvailable() ? result.gpuMs : -1.0;
                r.wallMs = result.wallMs;
                measure(r, result.image, converged[k]);
                if (!quiet)
                    fmt::print("{} sweep {} {} slices: {} rmse {:.4g}\n", in.name, size.str(), slices,
                               fmtSeconds(r.wallMs / 1000.0), r.rmse);
                std::fflush(stdout);
                if (k == 0 && std::isfinite(r.rmse) && r.rmse < bestError) {
                    bestError = r.rmse;
                    bestImage = result.image;
                }
                out.rows.push_back(r);
            }
        }
        return bestImage;
    }

    // quality auto at the largest size, for each target error: the chooser's calibration and its
    // render, timed together (wall and GPU), the render measured against the converged reference.
    void qualityAuto(const Input& in, const Converged& converged) {
        const Size main = settings.sizes.front();
        for (double target : settings.autoErrors) {
            const auto started = std::chrono::steady_clock::now();
            const QualityChoice choice = chooseQuality(sweep, sized(in.scene, main, std::nullopt), {.error = target});
            const double wallMs =
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
            const RenderResult& result = *choice.result;
            const bool calibrated = std::find(std::begin(kErrorCalibrationLevels), std::end(kErrorCalibrationLevels),
                                              choice.setting.level) != std::end(kErrorCalibrationLevels);
            Row r = row(in, "auto", main);
            r.slices = choice.setting.slices;
            r.lightScale = choice.setting.lightScale;
            r.targetError = target;
            r.wallMs = wallMs;
            r.gpuMs = choice.timesAreWall || !result.gpuTimeAvailable()
                          ? -1.0
                          : choice.calibrationGpuMs + (calibrated ? 0.0 : result.gpuMs);
            measure(r, result.image, converged);
            if (!quiet)
                fmt::print("{} quality auto {} error {}: {} slices, light_scale {:.3g}: {} rmse {:.4g} mean rel. {:.4g}\n",
                           in.name, main.str(), target, r.slices, r.lightScale, fmtSeconds(r.wallMs / 1000.0), r.rmse,
                           r.meanRelError);
            std::fflush(stdout);
            out.rows.push_back(r);
        }
    }
};

// Measures every scene; returns kExitOk, or prints why and returns the code to exit with.
int measureAll(vk::Context& context, const Settings& settings, const std::vector<Input>& inputs,
               const fs::path& outDir, bool quiet, Measurements& out) {
    try {
        Renderer sweep(context);
        ReferenceRenderer reference(context);
        Measurer measurer{settings, context.deviceInfo().name, quiet, outDir, sweep, reference, out};
        for (const Input& in : inputs) measurer.scene(in);
    } catch (const std::invalid_argument& e) {
        fmt::print(stderr, "caustica report: error: {}\n", e.what());
        return kExitInvalid;
    } catch (const ResourceError& e) {
        fmt::print(stderr, "caustica report: error: {}\n", e.what());
        return kExitInvalid;
    } catch (const std::exception& e) {
        fmt::print(stderr, "caustica report: error: {}\n", e.what());
        return kExitFailure;
    }
    return kExitOk;
}

// Writing -----------------------------------------------------------------------------------

// One error-time plot per scene; false when gnuplot failed for any (each is still tried).
bool writePlots(const fs::path& outDir, const Measurements& m, const Settings& settings) {
    bool plotted = true;
    const fs::path work = fs::temp_directory_path() / fmt::format("caustica-report-{}", ::getpid());
    for (const std::string& scene : m.sceneNames)
        if (!writePlot(outDir / (scene + "-error-time.png"), scene, m.rows, settings, work / scene)) {
            fmt::print(stderr, "caustica report: warning: gnuplot failed for {}\n", scene);
            plotted = false;
        }
    fs::remove_all(work);
    return plotted;
}

// The end of README.md: the command that makes this report again, and the settings.
std::string howThisWasMade(const ReportCliOptions& options, const Settings& settings, const std::vector<Input>& inputs,
                           double totalSeconds) {
    std::string md = "## How this was made\n\n";
    std::string sizes, slices, spp, scenes;
    for (const Size& s : settings.sizes) sizes += (sizes.empty() ? "" : ",") + s.str();
    for (int s : settings.slices) slices += (slices.empty() ? "" : ",") + std::to_string(s);
    for (int s : settings.spp) spp += (spp.empty() ? "" : ",") + std::to_string(s);
    for (const Input& in : inputs) scenes += " " + in.path;
    std::string autoErrors;
    for (double e : settings.autoErrors) autoErrors += fmt::format("{}{:g}", autoErrors.empty() ? "" : ",", e);
    md += fmt::format("    caustica report{}{} --sizes {} --slices {} --spp {} --auto-errors {} --out {}\n\n",
                      options.quick ? " --quick" : "", scenes, sizes, slices, spp, autoErrors, options.out);
    md += fmt::format("Sizes {}, slices {}, reference spp {} (the last is the converged image, seed {}; the "
                      "series uses seeds {}…), one light path per pixel and pass. The whole run took {}.\n",
                      sizes, slices, spp, kConvergedSeed, kConvergedSeed + 1, fmtSeconds(totalSeconds));
    return md;
}

void writeText(const fs::path& path, const std::string& text) {
    std::ofstream out(path);
    out << text;
    if (!out) throw std::runtime_error("cannot write " + path.string());
}

// What a run knows besides its measurements, for README.md.
struct RunFacts {
    std::string device;      // name and driver
    std::string loadBefore;  // load average before the measurements
    bool plots = false;      // gnuplot was found
    double totalSeconds = 0.0;
};

// report.csv, the plots and README.md; throws when a file cannot be written.
void writeReport(const fs::path& outDir, const ReportCliOptions& options, const Settings& settings,
                 const std::vector<Input>& inputs, const Measurements& m, const RunFacts& facts) {
    report::writeCsv((outDir / "report.csv").string(), m.rows);
    const bool plotted = facts.plots && writePlots(outDir, m, settings);
    const std::string machine =
        fmt::format("{}, {} logical cores, load average {} (1/5/15 min) before and {} after", cpuModel(),
                    std::thread::hardware_concurrency(), facts.loadBefore, loadAverage());
    std::string md = summary(m.rows, m.sceneNames, settings, facts.device, machine, plotted, m.convergedSeconds);
    md += howThisWasMade(options, settings, inputs, facts.totalSeconds);
    writeText(outDir / "README.md", md);
}

int runReport(const ReportCliOptions& options) {
    const std::optional<Settings> settings = chooseSettings(options);
    if (!settings) return kExitInvalid;
    const std::vector<std::string> paths = scenePaths(options.scenes);
    if (paths.empty()) {
        fmt::print(stderr, "caustica report: error: no scenes given and no samples/fig*.scene found\n");
        return kExitInvalid;
    }
    for (const std::string& path : paths) {
        // `--spp 4 16` leaves 16 among the scenes: say how the lists are written.
        if (!path.empty() && path.find_first_not_of("0123456789.,x") == std::string::npos && !fs::exists(path)) {
            fmt::print(stderr,
                       "caustica report: error: '{}' is not a scene file; --sizes, --slices and --spp take one "
                       "comma-separated list each (--spp 4,16)\n",
                       path);
            return kExitInvalid;
        }
    }
    std::vector<Input> inputs;
    if (const int code = loadInputs(paths, inputs); code != kExitOk) return code;

    const fs::path outDir = options.out;
    try {
        fs::create_directories(outDir);
    } catch (const std::exception& e) {
        fmt::print(stderr, "caustica report: error: {}\n", e.what());
        return kExitFailure;
    }

    int openCode = kExitOk;
    const std::unique_ptr<vk::Context> context =
        openContext("report", options.device, options.validate, options.quiet, openCode);
    if (!context) return openCode;
    RunFacts facts;
    facts.device = fmt::format("{} ({})", context->deviceInfo().name, context->deviceInfo().driver);
    facts.loadBefore = loadAverage();
    facts.plots = gnuplotAvailable();
    if (!facts.plots) fmt::print(stderr, "caustica report: warning: gnuplot not found, the plots are skipped\n");

    Measurements measured;
    const auto started = std::chrono::steady_clock::now();
    if (const int code = measureAll(*context, *settings, inputs, outDir, options.quiet, measured); code != kExitOk)
        return code;
    facts.totalSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

    try {
        writeReport(outDir, options, *settings, inputs, measured, facts);
    } catch (const std::exception& e) {
        fmt::print(stderr, "caustica report: error: {}\n", e.what());
        return kExitFailure;
    }
    if (!options.quiet)
        fmt::print("wrote {} ({} rows), took {}\n", (outDir / "report.csv").string(), measured.rows.size(),
                   fmtSeconds(facts.totalSeconds));
    std::fflush(stdout);
    return context->validationEnabled() ? validationExitCode("report", *context) : kExitOk;
}

const RegisterCommand registerReport(50, [](CLI::App& app) -> std::function<int()> {
    auto options = std::make_shared<ReportCliOptions>();
    CLI::App* sub = app.add_subcommand(
        "report", "Measure the sweep against the converged reference: CSV, error-time plots, images, summary");
    sub->add_option("scenes", options->scenes, "Scene files (default: the paper's figures, samples/fig*.scene)");
    sub->add_option("--out", options->out, "Folder to write (the converged references are cached in DIR/cache)")
        ->capture_default_str();
    sub->add_flag("--quick", options->quick, "Tiny sizes and few settings (48x36 and 24x18, slices 8,16,32, spp 4,16,64)");
    sub->add_option("--width", options->width, "Largest image width (with --height; also half and quarter sizes)");
    sub->add_option("--height", options->height, "Largest image height");
    // The lists take one comma-separated word each, so that scenes after them stay scenes.
    sub->add_option("--sizes", options->sizes, "Sizes, WxH,... (default 320x240,160x120,80x60)")
        ->delimiter(',')
        ->allow_extra_args(false);
    sub->add_option("--slices", options->slices, "Slice counts of the sweep (default 32,64,128,256,512,1024)")
        ->delimiter(',')
        ->allow_extra_args(false);
    sub->add_option("--spp", options->spp,
                    "Reference sample counts; the highest is the converged image (default 4,16,64,256,1024)")
        ->delimiter(',')
        ->allow_extra_args(false);
    sub->add_option("--auto-errors", options->autoErrors,
                    "Target errors of quality auto, measured at the largest size (default 0.04,0.02,0.01; --quick "
                    "0.04,0.02)")
        ->delimiter(',')
        ->allow_extra_args(false);
    sub->add_option("--device", options->device, "Vulkan device: index or part of its name (see `caustica devices`)");
    sub->add_flag("--validate", options->validate,
                  "Run with the Vulkan validation layer; any message fails the command (also CAUSTICA_VALIDATE=1)");
    sub->add_flag("-q,--quiet", options->quiet, "Print nothing but errors");
    return [sub, options]() { return sub->parsed() ? runReport(*options) : -1; };
});

}  // namespace

}  // namespace caustica::cli
