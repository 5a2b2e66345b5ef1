// `caustica compare` run as a program on small images written here.
#include <caustica/image.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "cli_test.hpp"

namespace fs = std::filesystem;
using caustica::ImageRGBA;
using caustica::writeImage;

namespace {

using caustica::test::RunResult;
using caustica::test::runCaustica;

std::string quoted(const fs::path& path) { return "'" + path.string() + "'"; }

// `name value` lines into a map.
std::map<std::string, std::string> parseLines(const std::string& text) {
    std::map<std::string, std::string> values;
    std::istringstream in(text);
    std::string name, value;
    while (in >> name >> value) values[name] = value;
    return values;
}

ImageRGBA constant(int w, int h, float v) {
    ImageRGBA image(w, h);
    for (std::size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = (i % 4 == 3) ? 1.0f : v;
    return image;
}

class CliCompareTest : public ::testing::Test {
protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir = fs::temp_directory_path() /
              (std::string("caustica_cli_compare_") + info->name() + "_" + std::to_string(::getpid()));
        fs::remove_all(dir);
        fs::create_directories(dir);
        // reference: 0.5 everywhere; test: 0.75 in the left half -> rmse sqrt(0.25^2 / 2).
        ImageRGBA ref = constant(8, 4, 0.5f);
        ImageRGBA test = ref;
        for (int y = 0; y < 4; ++y)
            for (int x = 0; x < 4; ++x)
                for (int c = 0; c < 3; ++c) test.at(x, y)[c] = 0.75f;
        ImageRGBA mask = constant(8, 4, 0.0f);
        for (int y = 0; y < 4; ++y)
            for (int x = 4; x < 8; ++x)
                for (int c = 0; c < 3; ++c) mask.at(x, y)[c] = 1.0f;
        writeImage((dir / "ref.exr").string(), ref);
        writeImage((dir / "test.exr").string(), test);
        writeImage((dir / "mask.png").string(), mask);
        writeImage((dir / "small.exr").string(), constant(3, 3, 0.5f));
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
    fs::path dir;
};

}  // namespace

TEST_F(CliCompareTest, PrintsOneMetricPerLine) {
    RunResult r = runCaustica("compare " + quoted(dir / "test.exr") + " " + quoted(dir / "ref.exr"));
    ASSERT_EQ(r.exitCode, 0) << r.output;
    auto values = parseLines(r.output);
    for (const char* name : {"rmse", "psnr", "mean_rel_error", "ssim", "pixels", "non_finite"})
        ASSERT_TRUE(values.count(name)) << name << " missing in:\n" << r.output;
    EXPECT_EQ(values.size(), 6u) << r.output;
    const double rmse = std::stod(values["rmse"]);
    EXPECT_NEAR(rmse, 0.25 / std::sqrt(2.0), 1e-6);
    EXPECT_NEAR(std::stod(values["psnr"]), 20.0 * std::log10(0.5 / rmse), 1e-4);
    EXPECT_NEAR(std::stod(values["mean_rel_error"]), 0.5 * 0.25 / 0.51, 1e-6);
    EXPECT_LT(std::stod(values["ssim"]), 1.0);
    EXPECT_EQ(values["pixels"], "32");
    EXPECT_EQ(values["non_finite"], "0");
}

TEST_F(CliCompareTest, MaskAndEpsilon) {
    RunResult r = runCaustica("compare " + quoted(dir / "test.exr") + " " + quoted(dir / "ref.exr") + " --mask " +
                              quoted(dir / "mask.png"));
    ASSERT_EQ(r.exitCode, 0) << r.output;
    auto values = parseLines(r.output);
    EXPECT_EQ(values["pixels"], "16");
    EXPECT_EQ(std::stod(values["rmse"]), 0.0);

    r = runCaustica("compare " + quoted(dir / "test.exr") + " " + quoted(dir / "ref.exr") + " --epsilon 0");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NEAR(std::stod(parseLines(r.output)["mean_rel_error"]), 0.25, 1e-6);
}

TEST_F(CliCompareTest, Json) {
    RunResult r = runCaustica("compare " + quoted(dir / "test.exr") + " " + quoted(dir / "ref.exr") + " --json");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    ASSERT_FALSE(r.output.empty());
    EXPECT_EQ(r.output.front(), '{') << r.output;
    EXPECT_NE(r.output.find('}'), std::string::npos) << r.output;
    for (const char* key : {"\"rmse\": ", "\"psnr\": ", "\"mean_rel_error\": ", "\"ssim\": ", "\"pixels\": 32",
                            "\"non_finite\": 0"})
        EXPECT_NE(r.output.find(key), std::string::npos) << key << " missing in " << r.output;
    const auto at = r.output.find("\"rmse\": ") + 8;
    EXPECT_NEAR(std::stod(r.output.substr(at)), 0.25 / std::sqrt(2.0), 1e-6);

    // Identical images: PSNR is infinite, which JSON cannot hold.
    r = runCaustica("compare " + quoted(dir / "ref.exr") + " " + quoted(dir / "ref.exr") + " --json");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("\"psnr\": null"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("inf"), std::string::npos) << r.output;
}

TEST_F(CliCompareTest, MissingFileExitsTwo) {
    RunResult r = runCaustica("compare " + quoted(dir / "nope.exr") + " " + quoted(dir / "ref.exr"));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("caustica compare: error: "), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("nope.exr"), std::string::npos) << r.output;

    r = runCaustica("compare " + quoted(dir / "test.exr") + " " + quoted(dir / "ref.exr") + " --mask " +
                    quoted(dir / "nomask.png"));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("nomask.png"), std::string::npos) << r.output;
}

// A number out of its range is named with its bound, not with CLI11's range up to the largest
// double.
TEST_F(CliCompareTest, NegativeEpsilonNamesTheBound) {
    RunResult r = runCaustica("compare " + quoted(dir / "test.exr") + " " + quoted(dir / "ref.exr") + " --epsilon -1");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("--epsilon: must be at least 0, not -1"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("1797693"), std::string::npos) << r.output;
}

TEST_F(CliCompareTest, UnreadableFileExitsTwo) {
    { std::FILE* f = std::fopen((dir / "junk.exr").c_str(), "w"); std::fputs("not an image", f); std::fclose(f); }
    RunResult r = runCaustica("compare " + quoted(dir / "junk.exr") + " " + quoted(dir / "ref.exr"));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("caustica compare: error: "), std::string::npos) << r.output;
}

// A mask that covers no pixel leaves nothing to measure: an error, not a line of NaNs.
TEST_F(CliCompareTest, EmptyMaskExitsTwo) {
    writeImage((dir / "empty.png").string(), constant(8, 4, 0.0f));
    RunResult r = runCaustica("compare " + quoted(dir / "test.exr") + " " + quoted(dir / "ref.exr") + " --mask " +
                              quoted(dir / "empty.png"));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("covers no pixel"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("rmse"), std::string::npos) << r.output;
}

TEST_F(CliCompareTest, SizeMismatchExitsTwo) {
    RunResult r = runCaustica("compare " + quoted(dir / "small.exr") + " " + quoted(dir / "ref.exr"));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("caustica compare: error: "), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("3x3"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("8x4"), std::string::npos) << r.output;
}

TEST_F(CliCompareTest, MissingArgumentIsAUsageError) {
    RunResult r = runCaustica("compare " + quoted(dir / "ref.exr"));
    EXPECT_EQ(r.exitCode, 2) << r.output;
}
