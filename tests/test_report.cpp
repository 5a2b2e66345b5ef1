// `caustica report --quick` run as a program on the ellipsoid sample: the CSV's header and rows,
// and the shape of the curves (the reference's error falls with samples; the sweep's error stays
// finite and does not grow with slices).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "cli_test.hpp"

namespace fs = std::filesystem;

namespace {

using caustica::test::RunResult;
using caustica::test::runCaustica;

// One CSV line into fields ("..." quoting with "" for a quote).
std::vector<std::string> splitCsv(const std::string& line) {
    std::vector<std::string> fields(1);
    bool quoted = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
        const char c = line[i];
        if (quoted) {
            if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') fields.back() += '"', ++i;
            else if (c == '"') quoted = false;
            else fields.back() += c;
        } else if (c == '"') {
            quoted = true;
        } else if (c == ',') {
            fields.emplace_back();
        } else {
            fields.back() += c;
        }
    }
    return fields;
}

TEST(Report, QuickReportHasTheColumnsAndTheCurvesHaveTheirShape) {
    const fs::path dir = fs::temp_directory_path() / ("caustica_report_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    const std::string scene = std::string(CAUSTICA_SOURCE_DIR) + "/samples/fig4-ellipsoid.scene";
    const RunResult run = runCaustica("report --quick --out '" + dir.string() + "' '" + scene + "'");
    ASSERT_EQ(run.exitCode, 0) << run.output;

    std::ifstream csv(dir / "report.csv");
    ASSERT_TRUE(csv) << run.output;
    std::string line;
    ASSERT_TRUE(std::getline(csv, line));
    EXPECT_EQ(line, "scene,method,width,height,slices,spp,device,gpu_ms,wall_ms,rmse,psnr,mean_rel_error,ssim,"
                    "target_error,light_scale");

    struct Point {
        int setting;
        double rmse, meanRel;
    };
    std::vector<Point> reference, sweep;
    std::vector<std::vector<std::string>> autoRows;
    int rows = 0, converged = 0;
    while (std::getline(csv, line)) {
        const auto f = splitCsv(line);
        ASSERT_EQ(f.size(), 15u) << line;
        ++rows;
        EXPECT_EQ(f[0], "fig4-ellipsoid");
        ASSERT_TRUE(f[1] == "sweep" || f[1] == "reference" || f[1] == "auto") << line;
        if (f[1] == "auto") {
            autoRows.push_back(f);
            continue;
        }
        EXPECT_TRUE(f[13].empty() && f[14].empty()) << line;
        EXPECT_FALSE(f[6].empty()) << "device: " << line;
        EXPECT_GE(std::stod(f[8]), 0.0) << line;
        if (f[1] == "sweep") {
            EXPECT_TRUE(f[5].empty()) << line;
            ASSERT_FALSE(f[4].empty()) << line;
            ASSERT_FALSE(f[9].empty()) << line;
            if (f[2] == "48" && f[3] == "36") sweep.push_back({std::stoi(f[4]), std::stod(f[9]), std::stod(f[11])});
        } else {
            EXPECT_TRUE(f[4].empty()) << line;
            ASSERT_FALSE(f[5].empty()) << line;
            if (f[9].empty()) {
                ++converged;  // the converged image itself: the yardstick, not measured
                continue;
            }
            // Its mean relative error: at 48 x 36 the RMSE of a few passes is decided by the few
            // brightest pixels (a photon on the glossy floor, seen directly or through the glass).
            if (f[2] == "48" && f[3] == "36") reference.push_back({std::stoi(f[5]), std::stod(f[9]), std::stod(f[11])});
        }
    }
    EXPECT_EQ(rows, 2 + 2 + 2 * 3 + 2);  // converged at 2 sizes, 2 reference runs, sweep 2 sizes x 3 slices, 2 auto
    EXPECT_EQ(converged, 2);

    // quality auto at the largest size for the targets 0.04 and 0.02: measured, the time of its
    // calibration (three renders) included, and no fewer slices for the smaller target.
    ASSERT_EQ(autoRows.size(), 2u);
    for (const auto& f : autoRows) {
        EXPECT_EQ(f[2], "48");
        EXPECT_EQ(f[3], "36");
        EXPECT_TRUE(f[5].empty()) << "no spp";
        EXPECT_GE(std::stoi(f[4]), 16);
        EXPECT_GT(std::stod(f[14]), 0.0) << "light_scale";
        EXPECT_TRUE(std::isfinite(std::stod(f[11]))) << "mean relative error";
    }
    EXPECT_EQ(std::stod(autoRows[0][13]), 0.04);
    EXPECT_EQ(std::stod(autoRows[1][13]), 0.02);
    EXPECT_GE(std::stoi(autoRows[1][4]), std::stoi(autoRows[0][4]));

    ASSERT_GE(reference.size(), 2u);
    std::sort(reference.begin(), reference.end(), [](auto& a, auto& b) { return a.setting < b.setting; });
    EXPECT_LT(reference.back().meanRel, reference.front().meanRel) << "the reference's error (mean relative) falls with samples";

    // The sweep's error settles as the planes grow: its mean relative error by at most half again
    // over the least, its RMSE (at 48 x 36 decided by a few pixels at the glass's rim, where one
    // view ray per pixel meets the inner highlight or misses it) by at most twice.
    ASSERT_EQ(sweep.size(), 3u);
    std::sort(sweep.begin(), sweep.end(), [](auto& a, auto& b) { return a.setting < b.setting; });
    double least = INFINITY, leastRel = INFINITY;
    for (const Point& p : sweep) {
        EXPECT_TRUE(std::isfinite(p.rmse)) << p.setting << " slices";
        least = std::min(least, p.rmse);
        leastRel = std::min(leastRel, p.meanRel);
    }
    EXPECT_LE(sweep.back().meanRel, 1.5 * leastRel) << "the sweep's error does not explode with slices";
    EXPECT_LE(sweep.back().rmse, 2.0 * least) << "the sweep's error does not explode with slices";

    EXPECT_TRUE(fs::exists(dir / "README.md"));
    {
        std::ifstream readme(dir / "README.md");
        const std::string text((std::istreambuf_iterator<char>(readme)), std::istreambuf_iterator<char>());
        EXPECT_NE(text.find("## quality auto (48x36)"), std::string::npos);
        EXPECT_NE(text.find("| fig4-ellipsoid | 0.04 | "), std::string::npos) << text;
    }
    EXPECT_TRUE(fs::exists(dir / "fig4-ellipsoid-images.png"));
    if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) EXPECT_TRUE(fs::exists(dir / "fig4-ellipsoid-error-time.png"));
    // The converged references are cached by scene content, size, spp and seed.
    int cached = 0;
    for (const auto& entry : fs::directory_iterator(dir / "cache")) cached += entry.path().extension() == ".exr";
    EXPECT_EQ(cached, 4);  // image and coverage at 2 sizes
    fs::remove_all(dir);
}

}  // namespace
