// The program's answers to mistakes on its command line: options named as they were typed, the
// nearest command for a misspelt one, lists that leave the scenes after them alone, sizes above the
// limits caught as option errors, output files named as asked, and the formats that can be written.
#include <filesystem>
#include <fstream>
#include <ostream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

#include <caustica/image.hpp>

#include "cli_test.hpp"

namespace fs = std::filesystem;
using caustica::test::RunResult;
using caustica::test::runCaustica;

namespace {

fs::path tempDir() {
    return caustica::test::processScratchDir("caustica-cli-errors");
}

std::string quoted(const fs::path& path) { return "'" + path.string() + "'"; }

// A scene small enough to render in moments on a CPU driver.
fs::path tinyScene() {
    const fs::path path = tempDir() / "tiny.scene";
    std::ofstream(path) << "render { width 8 height 6 slices 2 }\n"
                           "light { direction 0 -1 -1 irradiance 1 1 1 }\n"
                           "material m { }\n"
                           "object o { material m sphere { center 0 0 0 radius 1 } }\n";
    return path;
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

struct OptionCase {
    const char* command;
    const char* option;
    const char* key;
    const char* value;
};

void PrintTo(const OptionCase& c, std::ostream* out) { *out << c.command << " " << c.option << " " << c.value; }

class CliOptionName : public ::testing::TestWithParam<OptionCase> {};

}  // namespace

// `render scene --width 0` says `--width 0`, not the `--set width=0` it is carried out as.
TEST_P(CliOptionName, ErrorNamesTheOptionAsTyped) {
    const OptionCase c = GetParam();
    const RunResult r =
        runCaustica(std::string(c.command) + " " + quoted(tinyScene()) + " " + c.option + " " + c.value);
    EXPECT_EQ(r.exitCode, 2) << r.output;
    // Located as a --set argument is: at the option, as typed.
    EXPECT_TRUE(contains(r.output, std::string(c.option) + " " + c.value + ": error: '" + c.key +
                                       "' must be a whole number from 1 to 8192, got " + c.value + "\n"))
        << r.output;
    EXPECT_FALSE(contains(r.output, "--set")) << r.output;
}

INSTANTIATE_TEST_SUITE_P(
    Commands, CliOptionName,
    ::testing::Values(OptionCase{"render", "--width", "width", "0"}, OptionCase{"render", "--height", "height", "0"},
                      OptionCase{"render", "--slices", "slices", "0"},
                      OptionCase{"render", "--width", "width", "9000"},
                      OptionCase{"reference", "--width", "width", "0"},
                      OptionCase{"reference", "--height", "height", "-1"},
                      OptionCase{"view", "--slices", "slices", "0"}, OptionCase{"bench", "--slices", "slices", "0"}),
    [](const ::testing::TestParamInfo<OptionCase>& info) {
        std::string name = std::string(info.param.command) + "_" + (info.param.option + 2) + "_" + info.param.value;
        for (char& ch : name)
            if (ch == '-') ch = 'm';
        return name;
    });

// The viewer's own --width and --height (its window) name themselves too, before any window opens.
TEST(CliView, WindowSizeErrorNamesTheOptions) {
    const RunResult r = runCaustica("view " + quoted(tinyScene()) + " --width 8 --height 600");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_EQ(r.output, "caustica view: error: --width 8 --height 600: the window size must be within 16..8192\n");
    const fs::path shot = tempDir() / "shot.xyz";
    const RunResult s = runCaustica("view " + quoted(tinyScene()) + " --frames 1 --screenshot " + quoted(shot));
    EXPECT_EQ(s.exitCode, 2) << s.output;
    EXPECT_EQ(s.output, "caustica view: error: cannot write " + shot.string() +
                            ": unknown image format '.xyz', not one of " + caustica::describeWritableImageFormats() +
                            "\n");
}

TEST(CliCommand, UnknownCommandSuggestsTheNearest) {
    RunResult r = runCaustica("rendr scene.scene");
    EXPECT_EQ(r.exitCode, 2);
    EXPECT_EQ(r.output, "caustica: error: unknown command 'rendr': did you mean 'render'?\n");
    r = runCaustica("chek");
    EXPECT_EQ(r.exitCode, 2);
    EXPECT_EQ(r.output, "caustica: error: unknown command 'chek': did you mean 'check'?\n");
}

TEST(CliCommand, UnknownCommandWithNothingNearListsTheCommands) {
    const RunResult r = runCaustica("xyzzy");
    EXPECT_EQ(r.exitCode, 2);
    EXPECT_EQ(r.output.rfind("caustica: error: unknown command 'xyzzy' (commands: ", 0), 0u) << r.output;
    for (const char* command : {"check", " format", " render", " reference", " compare", " bench", " devices"})
        EXPECT_TRUE(contains(r.output, command)) << command << "\n" << r.output;
    // Known commands and the program's own options go on as before.
    EXPECT_EQ(runCaustica("--version").exitCode, 0);
    EXPECT_EQ(runCaustica("check " + quoted(tinyScene())).exitCode, 0);
}

// --spp, --slices and --sizes of `report` take one comma-separated word: the scene after them is a
// scene (here one that does not exist, so that nothing is measured), not one more list item.
TEST(CliReport, ListsLeaveTheSceneAfterThem) {
    for (const char* list : {"--spp 4,16", "--slices 8,16", "--sizes 16x12,8x6"}) {
        const RunResult r = runCaustica(std::string("report --quick ") + list + " /nonexistent/x.scene");
        EXPECT_EQ(r.exitCode, 2) << list << "\n" << r.output;
        EXPECT_TRUE(contains(r.output, "cannot open '/nonexistent/x.scene'")) << list << "\n" << r.output;
    }
}

// A list written with spaces leaves its later items among the scenes: the error says how to write it.
TEST(CliReport, AListWrittenWithSpacesIsExplained) {
    for (const char* list : {"--spp 4 16", "--slices 8 16", "--sizes 16x12 8x6"}) {
        const RunResult r = runCaustica(std::string("report --quick ") + list + " /nonexistent/x.scene");
        EXPECT_EQ(r.exitCode, 2) << list << "\n" << r.output;
        EXPECT_TRUE(contains(r.output, "is not a scene file; --sizes, --slices and --spp take one comma-separated list"))
            << list << "\n" << r.output;
    }
}

// Sizes and slices above the language's limits are option errors (exit 2) before any device is
// opened, not an exception out of the measuring loop.
TEST(CliReport, SizesAndSlicesAboveTheLimitsAreOptionErrors) {
    const std::string scene = quoted(tinyScene());
    const std::string out = " --out " + quoted(tempDir() / "report");
    RunResult r = runCaustica("report " + scene + out + " --sizes 9000x10");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_EQ(r.output, "caustica report: error: size '9000x10': width and height must be at most 8192\n");
    r = runCaustica("report " + scene + out + " --width 9000 --height 10");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_EQ(r.output, "caustica report: error: --width 9000 --height 10: each must be from 1 to 8192\n");
    r = runCaustica("report " + scene + out + " --slices 8,9000");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_EQ(r.output, "caustica report: error: --slices 9000: slices must be from 1 to 8192\n");
}

TEST(CliBench, SizeAboveTheLimitIsAnOptionError) {
    const RunResult r = runCaustica("bench " + quoted(tinyScene()) + " --sizes 16x12,9000x10");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_EQ(r.output, "caustica bench: error: --sizes: '9000x10': width and height must be at most 8192\n");
}

// As in render and view, --set has the last word over --slices.
TEST(CliBench, SetComesAfterSlices) {
    const RunResult r =
        runCaustica("bench " + quoted(tinyScene()) + " --sizes 8x8 --runs 1 --warmup 0 --slices 4 --set slices=3");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "tiny 8x8 3 slices")) << r.output;
}

TEST(CliRender, HelpListsTheExtensionsThatCanBeWritten) {
    for (const char* command : {"render", "reference"}) {
        const RunResult r = runCaustica(std::string(command) + " --help");
        ASSERT_EQ(r.exitCode, 0) << command;
        EXPECT_TRUE(contains(r.output, "Image to write, by its extension: " + caustica::describeWritableImageFormats()))
            << command << "\n" << r.output;
    }
}

// An unknown extension is refused before the render, with the extensions that work.
TEST(CliRender, UnknownExtensionIsRefusedBeforeTheRender) {
    const fs::path output = tempDir() / "image.xyz";
    const RunResult r = runCaustica("render " + quoted(tinyScene()) + " -o " + quoted(output));
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_EQ(r.output, "caustica render: error: cannot write " + output.string() +
                            ": unknown image format '.xyz', not one of " + caustica::describeWritableImageFormats() +
                            "\n");
    EXPECT_FALSE(fs::exists(output));
}

// A write that fails names the file asked for, never the temporary file it is written to first.
TEST(CliRender, FailedWriteNamesTheFileAskedFor) {
    const RunResult r = runCaustica("render " + quoted(tinyScene()) + " -q -o /proc/caustica-cli-test.png");
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_TRUE(contains(r.output, "caustica render: error: cannot write /proc/caustica-cli-test.png: ")) << r.output;
    EXPECT_FALSE(contains(r.output, ".tmp-")) << r.output;
}

// An object the bounds leave out is drawn by neither renderer: check and render say so, and the
// scene still renders.
TEST(CliRender, ObjectOutsideTheBoundsIsAWarning) {
    const fs::path scene = tempDir() / "outside.scene";
    std::ofstream(scene) << "render { width 8 height 6 slices 2 }\n"
                            "light { direction 0 -1 -1 irradiance 1 1 1 }\n"
                            "bounds { min -1 -1 -1 max 1 1 1 }\n"
                            "material m { }\n"
                            "object far { material m sphere { center 5 0 0 radius 1 } }\n";
    const std::string warning = scene.string() +
                                ":5:1: warning: object 'far' lies entirely outside the scene's bounds (min -1 -1 -1 "
                                "max 1 1 1): it is not drawn\n";
    RunResult r = runCaustica("check " + quoted(scene));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_EQ(r.output, warning);
    const fs::path output = tempDir() / "outside.png";
    r = runCaustica("render " + quoted(scene) + " -q -o " + quoted(output));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_EQ(r.output, warning);
    EXPECT_TRUE(fs::exists(output));
}

TEST(CliCheck, FileOverTheSizeLimitIsRefused) {
    const fs::path path = tempDir() / "huge.scene";
    {
        std::ofstream out(path, std::ios::binary);
        const std::string line = "# " + std::string(1021, 'x') + "\n";  // 1 KiB
        for (int i = 0; i < 16 * 1024; ++i) out << line;
        out << "\n";  // one byte over 16 MiB
    }
    const RunResult r = runCaustica("check " + quoted(path));
    fs::remove(path);
    EXPECT_EQ(r.exitCode, 2);
    EXPECT_EQ(r.output, "error: cannot read '" + path.string() + "': file too large (more than 16 MiB)\n");
}
