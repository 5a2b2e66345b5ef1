// `caustica check` and `caustica format` as a user runs them: exit codes, stdout and stderr.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <caustica/dsl/parser.hpp>

#include "cli_test.hpp"
#include "param_test.hpp"

namespace {

struct CliRun {
    int code = -1;
    std::string out, err;
};

std::string tempDir() {
    return caustica::test::processScratchDir("caustica-cli-test").string();
}

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

// Runs `caustica ARGS` with stdout and stderr captured to files.
CliRun runCaustica(const std::string& args) {
    std::string dir = tempDir();
    std::string out = dir + "/stdout", err = dir + "/stderr";
    std::string cmd = std::string("'") + CAUSTICA_BINARY + "' " + args + " >'" + out + "' 2>'" + err + "'";
    int status = std::system(cmd.c_str());
    CliRun r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
}

std::string writeFile(const std::string& name, const std::string& bytes) {
    std::string path = tempDir() + "/" + name;
    std::ofstream(path, std::ios::binary) << bytes;
    return path;
}

std::string sample(const std::string& name) { return std::string(CAUSTICA_SOURCE_DIR) + "/samples/" + name; }

const std::string kValid = "light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial m { }\n"
                           "object o { material m sphere { center 0 0 0 radius 1 } }\n";

}  // namespace

namespace {
const std::vector<std::string> kSamples = caustica::test::sceneFiles(std::string(CAUSTICA_SOURCE_DIR) + "/samples");
class CheckedSample : public ::testing::TestWithParam<std::string> {};
}  // namespace

TEST_P(CheckedSample, EverySamplePasses) {
    const std::filesystem::path path = GetParam();
    CliRun r = runCaustica("check '" + path.string() + "'");
    EXPECT_EQ(r.code, 0) << path << "\n" << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(r.err, "") << path;
    // And through the library.
    EXPECT_TRUE(caustica::loadSceneFile(path.string()).ok()) << path;
}

INSTANTIATE_TEST_SUITE_P(CliCheck, CheckedSample, ::testing::ValuesIn(kSamples), caustica::test::sceneFileName);

TEST(CliCheckSamples, AtLeastThreeAreChecked) { EXPECT_GE(kSamples.size(), 3u); }

TEST(CliCheck, SeveralFilesAtOnce) {
    CliRun r = runCaustica("check '" + sample("fig4-ellipsoid.scene") + "' '" + sample("fig6-vessel.scene") + "'");
    EXPECT_EQ(r.code, 0) << r.err;
}

TEST(CliCheck, InvalidSceneExitsTwoWithLocatedErrors) {
    std::string path = writeFile("bad.scene", "render { width 0 }\n" + kValid);
    CliRun r = runCaustica("check '" + path + "'");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(r.err, path + ":1:16: error: 'width' must be a whole number from 1 to 8192, got 0\n");
}

TEST(CliCheck, WarningsDoNotFail) {
    std::string path = writeFile("warn.scene", kValid + "material spare { }\n");
    CliRun r = runCaustica("check '" + path + "'");
    EXPECT_EQ(r.code, 0);
    EXPECT_EQ(r.err, path + ":4:1: warning: material 'spare' is not used\n");
}

TEST(CliCheck, OneBadFileAmongGoodOnes) {
    std::string bad = writeFile("bad2.scene", "object o { }\n");
    CliRun r = runCaustica("check '" + sample("fig4-ellipsoid.scene") + "' '" + bad + "'");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(bad + ":1:1: error: object 'o' is missing 'material'"), std::string::npos) << r.err;
}

TEST(CliCheck, MissingFile) {
    CliRun r = runCaustica("check /nonexistent/x.scene");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.err, "error: cannot open '/nonexistent/x.scene': No such file or directory\n");
    auto result = caustica::loadSceneFile("/nonexistent/x.scene");
    ASSERT_EQ(result.diagnostics.size(), 1u);
    EXPECT_EQ(result.diagnostics[0].message, "cannot open '/nonexistent/x.scene': No such file or directory");
    EXPECT_THROW(caustica::loadScene("/nonexistent/x.scene"), caustica::SceneError);
}

TEST(CliCheck, DirectoryIsNotAScene) {
    CliRun r = runCaustica("check '" + tempDir() + "'");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.err, "error: cannot open '" + tempDir() + "': Is a directory\n");
}

TEST(CliCheck, BinaryFileIsNotText) {
    std::string bytes = "\x7f" "ELF\x02\x01\x01";
    bytes += std::string(3, '\0');
    std::string path = writeFile("binary.scene", bytes);
    CliRun r = runCaustica("check '" + path + "'");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.err, path + ":1:8: error: not a text file (NUL byte)\n");
    std::string latin1 = writeFile("latin1.scene", "# caf\xe9\n" + kValid);
    r = runCaustica("check '" + latin1 + "'");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.err, latin1 + ":1:6: error: not a text file (invalid UTF-8)\n");
}

TEST(CliCheck, NoArgumentsIsAUsageError) {
    CliRun r = runCaustica("check");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("scene"), std::string::npos) << r.err;
}

TEST(CliCheck, Help) {
    CliRun r = runCaustica("check --help");
    EXPECT_EQ(r.code, 0);
    EXPECT_NE(r.out.find("Parse and validate scene files"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("Exit status"), std::string::npos) << r.out;
}

TEST(CliFormat, PrintsCanonicalForm) {
    std::string path = writeFile("fmt.scene", "# comment\n" + kValid);
    CliRun r = runCaustica("format '" + path + "'");
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(r.err, "");
    EXPECT_EQ(r.out,
              "light { direction 0 -1 -1 irradiance 1 1 1 }\n\nmaterial m { }\n\n"
              "object o {\n  material m\n  sphere { center 0 0 0 radius 1 }\n}\n");
}

namespace {
class FormattedSample : public ::testing::TestWithParam<const char*> {};
}  // namespace

TEST_P(FormattedSample, OutputOfEverySampleChecksAndIsStable) {
    const char* name = GetParam();
    CliRun r = runCaustica("format '" + sample(name) + "'");
    ASSERT_EQ(r.code, 0) << name << r.err;
    std::string path = writeFile(std::string("again-") + name, r.out);
    CliRun again = runCaustica("format '" + path + "'");
    EXPECT_EQ(again.code, 0);
    EXPECT_EQ(again.out, r.out) << name;
    EXPECT_EQ(runCaustica("check '" + path + "'").code, 0);
}

INSTANTIATE_TEST_SUITE_P(CliFormat, FormattedSample,
                         ::testing::Values("fig4-ellipsoid.scene", "fig5-perturbed.scene", "fig6-vessel.scene"),
                         [](const ::testing::TestParamInfo<const char*>& info) { return caustica::test::fileCaseName(info.param); });

TEST(CliFormat, InvalidSceneExitsTwoAndPrintsNothing) {
    std::string path = writeFile("badfmt.scene", "sphere { }\n");
    CliRun r = runCaustica("format '" + path + "'");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(r.err, path + ":1:1: error: unknown keyword 'sphere' at the top level\n" + path +
                         ": error: scene has no light\n");
    r = runCaustica("format /nonexistent.scene");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.err, "error: cannot open '/nonexistent.scene': No such file or directory\n");
}

TEST(CliFormat, Help) {
    CliRun r = runCaustica("format --help");
    EXPECT_EQ(r.code, 0);
    EXPECT_NE(r.out.find("canonical form"), std::string::npos) << r.out;
}

TEST(Cli, VersionAndHelpListTheSubcommands) {
    CliRun v = runCaustica("--version");
    EXPECT_EQ(v.code, 0);
    EXPECT_NE(v.out.find("caustica "), std::string::npos);
    CliRun cv = runCaustica("check --version");
    EXPECT_EQ(cv.code, 0);
    EXPECT_EQ(cv.out, v.out);
    CliRun h = runCaustica("--help");
    EXPECT_EQ(h.code, 0);
    auto check = h.out.find("\n  check "), format = h.out.find("\n  format ");
    ASSERT_NE(check, std::string::npos) << h.out;
    ASSERT_NE(format, std::string::npos) << h.out;
    EXPECT_LT(check, format);
}
