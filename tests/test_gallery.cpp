// `caustica gallery` run as a program on tiny scenes: the images, thumbnails and page it writes,
// the skip of up-to-date renders, a failed scene on the page and in the exit status, sharding and
// the merge; the page as headless Chromium draws it; and scripts/gallery-slurm on a one-node Slurm
// cluster started here (skipped, saying why, where the cluster cannot start).
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <caustica/image.hpp>

#include "cli_test.hpp"

namespace fs = std::filesystem;

namespace {

using caustica::test::RunResult;
using caustica::test::runCaustica;

std::string slurp(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

void write(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

std::string shellArg(const fs::path& path) { return "'" + path.string() + "'"; }

// A fresh directory under the temporary one, removed at the end of the test.
struct TempDir {
    fs::path path;
    explicit TempDir(const std::string& name)
        : path(fs::temp_directory_path() / ("caustica_gallery_" + name + "_" + std::to_string(::getpid()))) {
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
};

// A tiny scene: a grey sphere under a sky of `sky`, its title first.
std::string tinyScene(const std::string& title, const std::string& sky) {
    return "# " + title + "\n" +
           "render { width 48 height 36 slices 16 }\n"
           "camera { eye 0 0 3 target 0 0 0 up 0 1 0 fov 40 }\n"
           "light { direction 0 -1 -1 irradiance 1 1 1 }\n"
           "environment { radiance " + sky + " }\n"
           "bounds { min -1 -1 -1 max 1 1 1 }\n"
           "material grey { albedo 0.5 0.5 0.5 }\n"
           "object ball { material grey sphere { center 0 0 0 radius 0.3 } }\n";
}

const std::string kRed = "0.8 0.03 0.03", kGreen = "0.03 0.8 0.03", kBlue = "0.03 0.03 0.8";

// alpha (red sky, a title to escape), beta (green), gamma (blue); with `broken`, a fourth scene
// with an error on line 3, column 10.
void writeScenes(const fs::path& dir, bool broken) {
    write(dir / "alpha.scene", tinyScene("Red sky & a <grey> ball.", kRed));
    write(dir / "beta.scene", tinyScene("Green sky.", kGreen));
    write(dir / "gamma.scene", tinyScene("Blue sky.", kBlue));
    if (broken) write(dir / "broken.scene", "# Broken.\nrender { width 48 }\nmaterial m { albedo 0.5 0.5 }\n");
}

nlohmann::json manifest(const fs::path& dir) { return nlohmann::json::parse(slurp(dir / "gallery.json")); }

// name -> ok, from a gallery's manifest.
std::map<std::string, bool> entries(const fs::path& dir) {
    std::map<std::string, bool> out;
    const nlohmann::json m = manifest(dir);
    for (const auto& e : m.at("entries")) out[e.at("name").get<std::string>()] = e.at("ok").get<bool>();
    return out;
}

// The cards' scene names in the page, in order.
std::vector<std::string> cards(const fs::path& dir) {
    const std::string html = slurp(dir / "index.html");
    std::vector<std::string> names;
    const std::string marker = "id=\"scene-";
    for (auto at = html.find(marker); at != std::string::npos; at = html.find(marker, at + 1)) {
        const auto start = at + marker.size();
        names.push_back(html.substr(start, html.find('"', start) - start));
    }
    return names;
}

// The card of `name` in the page, from its opening tag to the next card.
std::string card(const fs::path& dir, const std::string& name) {
    const std::string html = slurp(dir / "index.html");
    const auto id = html.find("id=\"scene-" + name + "\"");
    if (id == std::string::npos) return {};
    const auto start = html.rfind("<div class=\"card", id);
    return html.substr(start, html.find("<div class=\"card", id) - start);
}

int count(const std::string& text, const std::string& what) {
    int n = 0;
    for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
}

// Mean linear RGB of an image.
std::array<double, 3> mean(const caustica::ImageRGBA& image) {
    std::array<double, 3> sum{};
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x)
            for (int c = 0; c < 3; ++c) sum[std::size_t(c)] += image.at(x, y)[c];
    for (double& s : sum) s /= double(image.width) * image.height;
    return sum;
}

}  // namespace

TEST(Gallery, RendersSkipsUpToDateScenesAndListsFailures) {
    TempDir tmp("local");
    const fs::path scenes = tmp.path / "scenes", out = tmp.path / "out";
    fs::create_directories(scenes);
    writeScenes(scenes, true);

    // First run: three rendered, the broken one listed; exit 2 (a scene was invalid).
    RunResult first = runCaustica("gallery " + shellArg(scenes) + " --out " + shellArg(out));
    EXPECT_EQ(first.exitCode, 2) << first.output;
    EXPECT_NE(first.output.find("[1/4] alpha"), std::string::npos) << first.output;
    EXPECT_NE(first.output.find("[4/4] gamma"), std::string::npos) << first.output;
    EXPECT_NE(first.output.find("3 rendered, 0 up to date, 1 failed"), std::string::npos) << first.output;

    const std::map<std::string, std::array<double, 3>> skies = {
        {"alpha", {0.8, 0.03, 0.03}}, {"beta", {0.03, 0.8, 0.03}}, {"gamma", {0.03, 0.03, 0.8}}};
    for (const auto& [name, sky] : skies) {
        const caustica::ImageRGBA png = caustica::readImage((out / "images" / (name + ".png")).string());
        const caustica::ImageRGBA exr = caustica::readImage((out / "images" / (name + ".exr")).string());
        const caustica::ImageRGBA thumb = caustica::readImage((out / "thumbs" / (name + ".png")).string());
        EXPECT_EQ(png.width, 48);
        EXPECT_EQ(png.height, 36);
        EXPECT_EQ(exr.width, 48);
        EXPECT_EQ(thumb.width, 256) << name;
        EXPECT_EQ(thumb.height, 192) << name;
        // The sky's colour dominates the image and its thumbnail alike.
        const std::size_t strongest = std::size_t(std::max_element(sky.begin(), sky.end()) - sky.begin());
        for (const auto& image : {exr, thumb}) {
            const auto m = mean(image);
            for (std::size_t c = 0; c < 3; ++c)
                if (c != strongest) EXPECT_GT(m[strongest], 3.0 * m[c]) << name << " channel " << c;
        }
        const auto a = mean(exr), b = mean(thumb);
        EXPECT_NEAR(a[strongest], b[strongest], 0.1 * a[strongest]) << name;
    }

    // The page: one card per scene in name order, titles escaped, the scene text, the failure.
    EXPECT_EQ(cards(out), (std::vector<std::string>{"alpha", "beta", "broken", "gamma"}));
    const std::string alpha = card(out, "alpha");
    EXPECT_NE(alpha.find("Red sky &amp; a &lt;grey&gt; ball."), std::string::npos) << alpha;
    EXPECT_EQ(alpha.find("<grey>"), std::string::npos) << alpha;
    EXPECT_NE(alpha.find("<details>"), std::string::npos);
    EXPECT_NE(alpha.find("radiance 0.8 0.03 0.03"), std::string::npos);
    EXPECT_NE(alpha.find("48x36"), std::string::npos);
    EXPECT_NE(alpha.find("<td>slices</td><td>16</td>"), std::string::npos);
    EXPECT_NE(alpha.find("href=\"images/alpha.png\""), std::string::npos);
    EXPECT_NE(alpha.find("src=\"thumbs/alpha.png\""), std::string::npos);
    EXPECT_NE(alpha.find("GPU time"), std::string::npos);
    const std::string broken = card(out, "broken");
    EXPECT_NE(broken.find("card failed"), std::string::npos) << broken;
    EXPECT_NE(broken.find("broken.scene:3:"), std::string::npos) << broken;
    EXPECT_NE(broken.find("<h2>Broken.</h2>"), std::string::npos) << broken;
    EXPECT_EQ(entries(out), (std::map<std::string, bool>{{"alpha", true}, {"beta", true}, {"broken", false}, {"gamma", true}}));

    // Second run: nothing to render, the images untouched.
    const auto stamp = fs::last_write_time(out / "images" / "alpha.exr");
    RunResult second = runCaustica("gallery " + shellArg(scenes) + " --out " + shellArg(out));
    EXPECT_EQ(second.exitCode, 2) << second.output;
    EXPECT_EQ(count(second.output, "up to date, skipped"), 3) << second.output;
    EXPECT_NE(second.output.find("0 rendered, 3 up to date, 1 failed"), std::string::npos) << second.output;
    EXPECT_EQ(second.output.find("device:"), std::string::npos) << "no device is opened for nothing";
    EXPECT_EQ(fs::last_write_time(out / "images" / "alpha.exr"), stamp);

    // A changed scene renders again, alone; the mended one too, and then the batch succeeds.
    write(scenes / "beta.scene", tinyScene("Green sky, brighter.", "0.03 0.9 0.03"));
    write(scenes / "broken.scene", tinyScene("Broken no more.", "0.5 0.5 0.5"));
    RunResult third = runCaustica("gallery " + shellArg(scenes) + " --out " + shellArg(out));
    EXPECT_EQ(third.exitCode, 0) << third.output;
    EXPECT_NE(third.output.find("[2/4] beta: rendering"), std::string::npos) << third.output;
    EXPECT_NE(third.output.find("[1/4] alpha: up to date, skipped"), std::string::npos) << third.output;
    EXPECT_NE(third.output.find("2 rendered, 2 up to date, 0 failed"), std::string::npos) << third.output;
    EXPECT_NE(card(out, "beta").find("Green sky, brighter."), std::string::npos);

    // Other settings are other renders: --slices renders all again at the new count.
    RunResult fourth = runCaustica("gallery " + shellArg(scenes) + " --out " + shellArg(out) + " --slices 8");
    EXPECT_EQ(fourth.exitCode, 0) << fourth.output;
    EXPECT_NE(fourth.output.find("4 rendered, 0 up to date"), std::string::npos) << fourth.output;
    EXPECT_NE(card(out, "gamma").find("<td>slices</td><td>8</td>"), std::string::npos);

    // A scene that left the batch leaves the page and its files.
    fs::remove(scenes / "broken.scene");
    RunResult fifth = runCaustica("gallery " + shellArg(scenes) + " --out " + shellArg(out) + " --slices 8");
    EXPECT_EQ(fifth.exitCode, 0) << fifth.output;
    EXPECT_EQ(cards(out), (std::vector<std::string>{"alpha", "beta", "gamma"}));
    EXPECT_FALSE(fs::exists(out / "images" / "broken.png"));

    // A batch of one scene into the full gallery: the others leave the page, not the disk, and the
    // whole batch brings their cards back.
    RunResult sixth = runCaustica("gallery " + shellArg(scenes / "alpha.scene") + " --out " + shellArg(out) + " --slices 8");
    EXPECT_EQ(sixth.exitCode, 0) << sixth.output;
    EXPECT_EQ(cards(out), (std::vector<std::string>{"alpha"}));
    EXPECT_TRUE(fs::exists(out / "images" / "beta.png")) << sixth.output;
    RunResult seventh = runCaustica("gallery " + shellArg(scenes) + " --out " + shellArg(out) + " --slices 8");
    EXPECT_EQ(seventh.exitCode, 0) << seventh.output;
    EXPECT_EQ(cards(out), (std::vector<std::string>{"alpha", "beta", "gamma"}));
}

TEST(Gallery, DeviceFailureIsListedAndExitsOne) {
    TempDir tmp("device");
    const fs::path scenes = tmp.path / "scenes", out = tmp.path / "out";
    fs::create_directories(scenes);
    writeScenes(scenes, false);
    // A device that does not exist: every scene fails with the reason, the batch goes on.
    RunResult run = runCaustica("gallery " + shellArg(scenes / "alpha.scene") + " " + shellArg(scenes / "beta.scene") +
                                " --out " + shellArg(out) + " --device no-such-device-here");
    EXPECT_EQ(run.exitCode, 2) << run.output;  // the option named no device: the input's fault
    EXPECT_EQ(entries(out), (std::map<std::string, bool>{{"alpha", false}, {"beta", false}}));
    EXPECT_NE(card(out, "beta").find("no-such-device-here"), std::string::npos) << card(out, "beta");

    // An image that cannot be written is the disk's fault: exit 1, listed, the others still rendered.
    fs::create_directories(out / "images" / "beta.exr");  // a directory where the file goes
    run = runCaustica("gallery " + shellArg(scenes / "alpha.scene") + " " + shellArg(scenes / "beta.scene") + " --out " +
                      shellArg(out));
    EXPECT_EQ(run.exitCode, 1) << run.output;
    EXPECT_EQ(entries(out), (std::map<std::string, bool>{{"alpha", true}, {"beta", false}}));
    EXPECT_NE(card(out, "beta").find("card failed"), std::string::npos);
}

TEST(Gallery, ShardsMergeIntoTheWholeBatch) {
    TempDir tmp("shards");
    const fs::path scenes = tmp.path / "scenes";
    fs::create_directories(scenes);
    writeScenes(scenes, true);
    const std::string base = "gallery " + shellArg(scenes) + " --width 32 --height 24 --slices 8";

    RunResult whole = runCaustica(base + " --out " + shellArg(tmp.path / "whole"));
    EXPECT_EQ(whole.exitCode, 2) << whole.output;
    RunResult one = runCaustica(base + " --shard 1/2 --out " + shellArg(tmp.path / "part-1"));
    EXPECT_EQ(one.exitCode, 2) << one.output;  // it holds the broken scene
    EXPECT_NE(one.output.find("part 1/2 of the 4 scenes"), std::string::npos) << one.output;
    RunResult two = runCaustica(base + " --shard 2/2 --out " + shellArg(tmp.path / "part-2"));
    EXPECT_EQ(two.exitCode, 0) << two.output;

    // Sorted by name, position modulo 2: alpha, broken | beta, gamma.
    EXPECT_EQ(entries(tmp.path / "part-1"), (std::map<std::string, bool>{{"alpha", true}, {"broken", false}}));
    EXPECT_EQ(entries(tmp.path / "part-2"), (std::map<std::string, bool>{{"beta", true}, {"gamma", true}}));
    EXPECT_EQ(manifest(tmp.path / "part-2").at("shard"), "2/2");

    RunResult merge = runCaustica("gallery --merge " + shellArg(tmp.path / "part-1") + " " + shellArg(tmp.path / "part-2") +
                                  " --out " + shellArg(tmp.path / "merged"));
    EXPECT_EQ(merge.exitCode, 2) << merge.output;  // the broken scene is still listed as failed
    EXPECT_EQ(entries(tmp.path / "merged"), entries(tmp.path / "whole"));
    EXPECT_EQ(cards(tmp.path / "merged"), cards(tmp.path / "whole"));
    EXPECT_TRUE(manifest(tmp.path / "merged").at("shard").is_null());
    for (const char* name : {"alpha", "beta", "gamma"}) {
        EXPECT_TRUE(fs::is_regular_file(tmp.path / "merged" / "images" / (std::string(name) + ".exr"))) << name;
        EXPECT_TRUE(fs::is_regular_file(tmp.path / "merged" / "thumbs" / (std::string(name) + ".png"))) << name;
    }
    EXPECT_NE(card(tmp.path / "merged", "broken").find("broken.scene:3:"), std::string::npos);

    // A missing part, a part given twice.
    RunResult missing =
        runCaustica("gallery --merge " + shellArg(tmp.path / "part-1") + " --out " + shellArg(tmp.path / "bad"));
    EXPECT_EQ(missing.exitCode, 2);
    EXPECT_NE(missing.output.find("part 2/2 is missing"), std::string::npos) << missing.output;
    EXPECT_NE(missing.output.find("missing entry 'beta'"), std::string::npos) << missing.output;
    RunResult twice = runCaustica("gallery --merge " + shellArg(tmp.path / "part-1") + " " + shellArg(tmp.path / "part-1") +
                                  " " + shellArg(tmp.path / "part-2") + " --out " + shellArg(tmp.path / "bad"));
    EXPECT_EQ(twice.exitCode, 2);
    EXPECT_NE(twice.output.find("part 1/2 given twice"), std::string::npos) << twice.output;
    EXPECT_NE(twice.output.find("overlapping entry 'alpha'"), std::string::npos) << twice.output;
    // The whole batch overlaps a part of it.
    RunResult overlap = runCaustica("gallery --merge " + shellArg(tmp.path / "whole") + " " + shellArg(tmp.path / "part-2") +
                                    " --out " + shellArg(tmp.path / "bad"));
    EXPECT_EQ(overlap.exitCode, 2);
    EXPECT_NE(overlap.output.find("overlapping entry 'beta'"), std::string::npos) << overlap.output;
    EXPECT_FALSE(fs::exists(tmp.path / "bad" / "index.html"));
    RunResult notGallery = runCaustica("gallery --merge " + shellArg(scenes) + " --out " + shellArg(tmp.path / "bad"));
    EXPECT_EQ(notGallery.exitCode, 2);
    EXPECT_NE(notGallery.output.find("no gallery here"), std::string::npos) << notGallery.output;

    // A part with no scene of the batch is an empty gallery, still a part.
    RunResult empty = runCaustica(base + " --shard 5/5 --out " + shellArg(tmp.path / "part-5-of-5"));
    EXPECT_EQ(empty.exitCode, 0) << empty.output;
    EXPECT_TRUE(manifest(tmp.path / "part-5-of-5").at("entries").empty());
    EXPECT_EQ(manifest(tmp.path / "part-5-of-5").at("batch").size(), 4u);

    // --shard is checked.
    for (const char* bad : {"0/2", "3/2", "1/0", "2", "a/b", "1/2/3"}) {
        RunResult r = runCaustica(base + " --shard " + bad + " --out " + shellArg(tmp.path / "bad"));
        EXPECT_EQ(r.exitCode, 2) << bad;
        EXPECT_NE(r.output.find("--shard '" + std::string(bad) + "'"), std::string::npos) << r.output;
    }
}

// The page -----------------------------------------------------------------------------------

namespace {

std::string findProgram(const std::vector<std::string>& names) {
    for (const std::string& name : names)
        for (const char* dir : {"/usr/bin", "/usr/sbin", "/usr/local/bin", "/bin", "/sbin"})
            if (::access((fs::path(dir) / name).c_str(), X_OK) == 0) return (fs::path(dir) / name).string();
    return {};
}

int shell(const std::string& command) {
    const int status = std::system(command.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The screenshot's pixels in 8-bit sRGB.
struct Screenshot {
    int width = 0, height = 0;
    std::vector<std::array<int, 3>> pixels;
    const std::array<int, 3>& at(int x, int y) const { return pixels[std::size_t(y) * width + x]; }
};

Screenshot loadScreenshot(const fs::path& path) {
    const caustica::ImageRGBA image = caustica::readImage(path.string());
    Screenshot s;
    s.width = image.width;
    s.height = image.height;
    auto encode = [](float v) {
        v = std::clamp(v, 0.0f, 1.0f);
        const float e = v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
        return int(std::lround(e * 255.0f));
    };
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            const float* p = image.at(x, y);
            s.pixels.push_back({encode(p[0]), encode(p[1]), encode(p[2])});
        }
    return s;
}

struct Box {
    int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1, count = 0;
    void add(int x, int y) {
        x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y), ++count;
    }
    int width() const { return x1 - x0 + 1; }
    int height() const { return y1 - y0 + 1; }
};

}  // namespace

TEST(GalleryPage, ChromiumShowsTheThumbnailsInAGrid) {
    const std::string chromium = findProgram({"chromium", "chromium-browser", "google-chrome"});
    if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (scripts/bootstrap installs it)";
    TempDir tmp("page");
    const fs::path scenes = tmp.path / "scenes", out = tmp.path / "out";
    fs::create_directories(scenes);
    writeScenes(scenes, false);
    RunResult run = runCaustica("gallery " + shellArg(scenes) + " --out " + shellArg(out) + " --slices 8");
    ASSERT_EQ(run.exitCode, 0) << run.output;

    const fs::path shot = tmp.path / "page.png";
    const std::string command = "HOME=" + shellArg(tmp.path) + " timeout 60 " + shellArg(chromium) +
                                " --headless --no-sandbox --disable-gpu --hide-scrollbars --no-first-run"
                                " --force-device-scale-factor=1 --window-size=1000,800 --screenshot=" +
                                shellArg(shot) + " " + shellArg("file://" + (out / "index.html").string()) +
                                " >" + shellArg(tmp.path / "chromium.log") + " 2>&1";
    ASSERT_EQ(shell(command), 0) << slurp(tmp.path / "chromium.log");
    ASSERT_TRUE(fs::exists(shot)) << slurp(tmp.path / "chromium.log");
    const Screenshot s = loadScreenshot(shot);
    ASSERT_EQ(s.width, 1000);
    ASSERT_EQ(s.height, 800);

    // Each thumbnail is a 256-pixel-wide region of its sky's colour; the page's background is
    // not red, green or blue.
    auto dominant = [](const std::array<int, 3>& p, int c) {
        return p[std::size_t(c)] > 120 && p[std::size_t(c)] > p[std::size_t((c + 1) % 3)] + 80 &&
               p[std::size_t(c)] > p[std::size_t((c + 2) % 3)] + 80;
    };
    // Rows with a run of at least 100 pixels of a colour count for it (not the blue links' text).
    std::array<Box, 3> boxes;
    int background = 0;
    for (int y = 0; y < s.height; ++y) {
        std::array<int, 3> inRow{}, run{};
        for (int x = 0; x < s.width; ++x)
            for (std::size_t c = 0; c < 3; ++c) {
                run[c] = dominant(s.at(x, y), int(c)) ? run[c] + 1 : 0;
                inRow[c] = std::max(inRow[c], run[c]);
            }
        for (int x = 0; x < s.width; ++x) {
            const auto& p = s.at(x, y);
            for (int c = 0; c < 3; ++c)
                if (inRow[std::size_t(c)] >= 100 && dominant(p, c)) boxes[std::size_t(c)].add(x, y);
            if (std::abs(p[0] - 0xf4) <= 3 && std::abs(p[1] - 0xf1) <= 3 && std::abs(p[2] - 0xea) <= 3) ++background;
        }
    }
    const char* names[] = {"alpha (red)", "beta (green)", "gamma (blue)"};
    for (int c = 0; c < 3; ++c) {
        const Box& b = boxes[std::size_t(c)];
        EXPECT_NEAR(b.width(), 256, 4) << names[c];
        EXPECT_NEAR(b.height(), 192, 4) << names[c];
        EXPECT_GT(b.count, 256 * 192 / 2) << names[c] << ": most of the thumbnail is sky";
    }
    // One row, in name order, a card's width apart.
    EXPECT_NEAR(boxes[1].y0, boxes[0].y0, 2);
    EXPECT_NEAR(boxes[2].y0, boxes[0].y0, 2);
    EXPECT_GT(boxes[1].x0, boxes[0].x1);
    EXPECT_GT(boxes[2].x0, boxes[1].x1);
    EXPECT_NEAR(boxes[2].x0 - boxes[1].x0, boxes[1].x0 - boxes[0].x0, 2);
    // The heading above the grid and the cards' text below the thumbnails are drawn.
    int headingInk = 0, cardInk = 0;
    for (int y = 0; y < boxes[0].y0; ++y)
        for (int x = 0; x < s.width; ++x) headingInk += s.at(x, y)[0] < 90;
    for (int y = boxes[0].y1 + 1; y < std::min(s.height, boxes[0].y1 + 120); ++y)
        for (int x = boxes[0].x0; x <= boxes[0].x1; ++x) cardInk += s.at(x, y)[0] < 90;
    EXPECT_GT(headingInk, 100) << "no heading drawn above the thumbnails";
    EXPECT_GT(cardInk, 100) << "no title or details drawn under the first thumbnail";
    EXPECT_GT(background, s.width * s.height / 4) << "the page background is missing";
}

// Slurm --------------------------------------------------------------------------------------

namespace {

int freePort() {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    address.sin_port = 0;
    socklen_t size = sizeof address;
    int port = -1;
    if (fd >= 0 && ::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0 &&
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &size) == 0)
        port = ntohs(address.sin_port);
    if (fd >= 0) ::close(fd);
    return port;
}

std::string tail(const fs::path& path, std::size_t bytes = 1500) {
    const std::string text = slurp(path);
    return text.size() <= bytes ? text : text.substr(text.size() - bytes);
}

// munged, slurmctld and slurmd on this host, as root, with their state in `dir`; stopped (the
// jobs first) when it goes out of scope.
class LocalSlurm {
public:
    explicit LocalSlurm(fs::path dir) : dir_(std::move(dir)) {}
    ~LocalSlurm() { stop(); }

    // Empty when the cluster is up with its node idle, else why not.
    std::string start() {
        if (::geteuid() != 0) return "the daemons need root";
        for (const char* program : {"munged", "munge", "slurmctld", "slurmd", "sbatch", "sinfo", "scancel"})
            if (findProgram({program}).empty()) return std::string(program) + " is not installed (scripts/bootstrap installs slurm-wlm and munge)";
        char host[256] = {};
        ::gethostname(host, sizeof host - 1);
        std::string name = host;
        name = name.substr(0, name.find('.'));
        const int ctldPort = freePort();
        int dPort = freePort();
        for (int i = 0; i < 10 && dPort == ctldPort; ++i) dPort = freePort();
        if (name.empty() || ctldPort < 0 || dPort < 0 || dPort == ctldPort) return "no host name or free ports";

        const fs::path munge = dir_ / "munge", state = dir_ / "state", spool = dir_ / "spool";
        for (const fs::path& d : {munge, state, spool}) fs::create_directories(d);
        fs::permissions(dir_, fs::perms::owner_all);
        fs::permissions(munge, fs::perms::owner_all);
        {
            std::ifstream random("/dev/urandom", std::ios::binary);
            std::string key(128, '\0');
            random.read(key.data(), std::streamsize(key.size()));
            write(munge / "munge.key", key);
            fs::permissions(munge / "munge.key", fs::perms::owner_read | fs::perms::owner_write);
        }
        socket_ = (munge / "munge.socket").string();
        std::ostringstream conf;
        conf << "ClusterName=caustica-test\n"
             << "SlurmctldHost=" << name << "(127.0.0.1)\n"
             << "SlurmctldPort=" << ctldPort << "\nSlurmdPort=" << dPort << "\n"
             << "SlurmUser=root\nSlurmdUser=root\n"
             << "AuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket=" << socket_ << "\n"
             << "StateSaveLocation=" << state.string() << "\nSlurmdSpoolDir=" << spool.string() << "\n"
             << "SlurmctldPidFile=" << (dir_ / "slurmctld.pid").string() << "\n"
             << "SlurmdPidFile=" << (dir_ / "slurmd.pid").string() << "\n"
             << "SlurmctldLogFile=" << (dir_ / "slurmctld.log").string() << "\n"
             << "SlurmdLogFile=" << (dir_ / "slurmd.log").string() << "\n"
             << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
             << "SelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\n"
             << "JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n"
             << "MpiDefault=none\nReturnToService=2\nSchedulerType=sched/backfill\n"
             << "NodeName=" << name << " NodeAddr=127.0.0.1 CPUs=" << std::max(1u, std::thread::hardware_concurrency())
             << " State=UNKNOWN\n"
             << "PartitionName=gallery Nodes=" << name << " Default=YES MaxTime=INFINITE State=UP OverSubscribe=FORCE\n";
        conf_ = (dir_ / "slurm.conf").string();
        write(conf_, conf.str());
        ::setenv("SLURM_CONF", conf_.c_str(), 1);

        spawn({"munged", "-F", "-f", "--key-file=" + (munge / "munge.key").string(), "--socket=" + socket_,
               "--pid-file=" + (munge / "munged.pid").string(), "--log-file=" + (munge / "munged.log").string(),
               "--seed-file=" + (munge / "munged.seed").string()},
              dir_ / "munged.out");
        if (!waitFor("munge -n -S '" + socket_ + "' 2>/dev/null | unmunge -S '" + socket_ + "' >/dev/null 2>&1", 10))
            return "munged did not start: " + tail(dir_ / "munged.out");
        spawn({"slurmctld", "-D", "-i", "-f", conf_}, dir_ / "slurmctld.out");
        spawn({"slurmd", "-D", "-N", name, "-f", conf_}, dir_ / "slurmd.out");
        if (!waitFor("sinfo -h -o %T 2>/dev/null | grep -qx idle", 30))
            return "the node did not come up idle: slurmctld: " + tail(dir_ / "slurmctld.out") + tail(dir_ / "slurmctld.log") +
                   " slurmd: " + tail(dir_ / "slurmd.out") + tail(dir_ / "slurmd.log");
        return {};
    }

    void stop() {
        if (pids_.empty()) return;
        shell("scancel --user=root >/dev/null 2>&1");
        for (auto it = pids_.rbegin(); it != pids_.rend(); ++it) {
            ::kill(*it, SIGTERM);
            bool ended = false;
            for (int i = 0; i < 100 && !ended; ++i) {
                ended = ::waitpid(*it, nullptr, WNOHANG) == *it;
                if (!ended) std::this_thread::sleep_for(std::chrono::milliseconds(100));
            }
            if (!ended) {
                ::kill(*it, SIGKILL);
                ::waitpid(*it, nullptr, 0);
            }
        }
        pids_.clear();
        ::unsetenv("SLURM_CONF");
    }

    const fs::path& dir() const { return dir_; }

private:
    void spawn(const std::vector<std::string>& argv, const fs::path& log) {
        const pid_t pid = ::fork();
        if (pid == 0) {
            const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
            if (fd >= 0) ::dup2(fd, 1), ::dup2(fd, 2);
            std::vector<char*> args;
            for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
            args.push_back(nullptr);
            ::execvp(args[0], args.data());
            ::_exit(127);
        }
        if (pid > 0) pids_.push_back(pid);
    }

    static bool waitFor(const std::string& check, int seconds) {
        for (int i = 0; i < seconds * 5; ++i) {
            if (shell(check) == 0) return true;
            std::this_thread::sleep_for(std::chrono::milliseconds(200));
        }
        return false;
    }

    fs::path dir_;
    std::string conf_, socket_;
    std::vector<pid_t> pids_;
};

}  // namespace

TEST(GallerySlurm, TwoShardsOnALocalClusterMergeIntoOnePage) {
    TempDir tmp("slurm");
    LocalSlurm cluster(tmp.path / "cluster");
    fs::create_directories(cluster.dir());
    if (const std::string why = cluster.start(); !why.empty()) GTEST_SKIP() << "no Slurm cluster on this machine: " << why;

    const fs::path scenes = tmp.path / "scenes", out = tmp.path / "out";
    fs::create_directories(scenes);
    writeScenes(scenes, false);
    const std::string script = std::string(CAUSTICA_SOURCE_DIR) + "/scripts/gallery-slurm";
    const std::string command = "timeout 180 " + shellArg(script) + " --shards 2 --out " + shellArg(out) +
                                " --caustica " + shellArg(CAUSTICA_BINARY) + " --wait -- " + shellArg(scenes) +
                                " --slices 8 2>&1";
    std::string output;
    if (FILE* pipe = ::popen(command.c_str(), "r")) {
        char buffer[4096];
        std::size_t n;
        while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) output.append(buffer, n);
        const int status = ::pclose(pipe);
        EXPECT_EQ(WIFEXITED(status) ? WEXITSTATUS(status) : -1, 0)
            << output << tail(out / "slurm" / "part-1.log") << tail(out / "slurm" / "part-2.log")
            << tail(out / "slurm" / "merge.log") << tail(cluster.dir() / "slurmctld.log");
    }
    EXPECT_NE(output.find("shards 1-2 submitted as job"), std::string::npos) << output;
    ASSERT_TRUE(fs::exists(out / "index.html")) << output;
    EXPECT_EQ(manifest(out / "part-1").at("shard"), "1/2");
    EXPECT_EQ(manifest(out / "part-2").at("shard"), "2/2");
    EXPECT_EQ(entries(out / "part-1"), (std::map<std::string, bool>{{"alpha", true}, {"gamma", true}}));
    EXPECT_EQ(entries(out / "part-2"), (std::map<std::string, bool>{{"beta", true}}));
    EXPECT_EQ(cards(out), (std::vector<std::string>{"alpha", "beta", "gamma"}));
    for (const char* name : {"alpha", "beta", "gamma"})
        EXPECT_TRUE(fs::is_regular_file(out / "thumbs" / (std::string(name) + ".png"))) << name;
    // Both jobs of the array ran on the cluster.
    EXPECT_NE(slurp(out / "slurm" / "part-1.log").find("[1/2] alpha"), std::string::npos);
    EXPECT_NE(slurp(out / "slurm" / "part-2.log").find("[1/1] beta"), std::string::npos);
    EXPECT_NE(slurp(out / "slurm" / "merge.log").find("merged 2 parts"), std::string::npos);
}

// A scene whose mesh model changes renders again, though its text is the same.
TEST(Gallery, AChangedMeshModelRendersAgain) {
    TempDir tmp("mesh");
    const fs::path scenes = tmp.path / "scenes", out = tmp.path / "out";
    fs::create_directories(scenes);
    const fs::path models = fs::path(CAUSTICA_SOURCE_DIR) / "tests" / "models";
    fs::copy_file(models / "box.glb", scenes / "model.glb");
    write(scenes / "boxed.scene", tinyScene("A mesh.", kRed) + "mesh box { file \"model.glb\"  scale 0.3 }\n");
    const std::string command = "gallery " + shellArg(scenes) + " --out " + shellArg(out) + " --slices 8";
    RunResult first = runCaustica(command);
    ASSERT_EQ(first.exitCode, 0) << first.output;
    RunResult same = runCaustica(command);
    EXPECT_NE(same.output.find("0 rendered, 1 up to date"), std::string::npos) << same.output;
    fs::copy_file(models / "ball-flat.glb", scenes / "model.glb", fs::copy_options::overwrite_existing);
    RunResult changed = runCaustica(command);
    EXPECT_NE(changed.output.find("1 rendered, 0 up to date"), std::string::npos) << changed.output;
}

TEST(Gallery, LinksToAnOddlyNamedSceneAreUrlEncoded) {
    TempDir tmp("names");
    const fs::path scenes = tmp.path / "scenes", out = tmp.path / "out";
    fs::create_directories(scenes);
    write(scenes / "sky #1?.scene", tinyScene("Odd name.", kRed));
    RunResult run = runCaustica("gallery " + shellArg(scenes) + " --out " + shellArg(out) + " --slices 8");
    ASSERT_EQ(run.exitCode, 0) << run.output;
    EXPECT_TRUE(fs::is_regular_file(out / "images" / "sky #1?.png"));
    const std::string html = card(out, "sky #1?");
    EXPECT_NE(html.find("href=\"images/sky%20%231%3F.png\""), std::string::npos) << html;
    EXPECT_NE(html.find("src=\"thumbs/sky%20%231%3F.png\""), std::string::npos) << html;
}

TEST(Gallery, OverridesApplyToEveryScene) {
    TempDir tmp("overrides");
    const fs::path scenes = tmp.path / "scenes", out = tmp.path / "out";
    fs::create_directories(scenes);
    writeScenes(scenes, false);
    // An override the scenes have no place for fails each of them, with the argument in the error.
    RunResult bad = runCaustica("gallery " + shellArg(scenes) + " --out " + shellArg(out) + " --set material.glass.ior=1.3");
    EXPECT_EQ(bad.exitCode, 2) << bad.output;
    EXPECT_EQ(entries(out), (std::map<std::string, bool>{{"alpha", false}, {"beta", false}, {"gamma", false}}));
    EXPECT_NE(card(out, "beta").find("--set material.glass.ior=1.3"), std::string::npos) << card(out, "beta");
    // A valid one applies: the sky of every scene turned grey.
    RunResult good = runCaustica("gallery " + shellArg(scenes) + " --out " + shellArg(out) +
                                 " --slices 8 --set environment.radiance=0.4,0.4,0.4");
    EXPECT_EQ(good.exitCode, 0) << good.output;
    for (const char* name : {"alpha", "beta", "gamma"}) {
        const auto m = mean(caustica::readImage((out / "images" / (std::string(name) + ".exr")).string()));
        EXPECT_NEAR(m[0], m[1], 0.05) << name;
        EXPECT_NEAR(m[1], m[2], 0.05) << name;
    }
}
