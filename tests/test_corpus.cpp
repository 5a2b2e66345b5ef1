// Replays the saved fuzzing corpus (tests/fuzz/corpus) through the properties the libFuzzer targets
// check (tests/fuzz/properties.hpp), in the normal build: a fixed pass over every saved input. Inputs
// the fuzzers found to break a property are also named regression tests at the end of this file.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#define CAUSTICA_PROPERTIES_PACK 1
#include "fuzz/properties.hpp"
#include "param_test.hpp"

namespace fs = std::filesystem;

namespace {

const fs::path kCorpus = fs::path(CAUSTICA_SOURCE_DIR) / "tests" / "fuzz" / "corpus";

std::vector<std::string> corpusFiles() {
    std::vector<std::string> names;
    std::error_code ec;
    for (auto& entry : fs::directory_iterator(kCorpus, ec))
        if (entry.is_regular_file()) names.push_back(entry.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

std::string readBytes(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Both fuzz targets' properties for one input given as bytes; the end-to-end one goes through a file.
void expectProperties(const std::string& bytes, const std::string& label) {
    EXPECT_EQ(caustica::fuzz::checkParse(bytes, label + ".scene"), "") << label;
    const fs::path file = fs::temp_directory_path() / ("caustica-corpus-" + label + ".scene");
    {
        std::ofstream out(file, std::ios::binary);
        out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    }
    EXPECT_EQ(caustica::fuzz::checkFile(file.string(), bytes), "") << label;
    fs::remove(file);
}

class Corpus : public ::testing::TestWithParam<std::string> {};

TEST_P(Corpus, KeepsEveryProperty) {
    const fs::path path = kCorpus / GetParam();
    const std::string bytes = readBytes(path);
    EXPECT_EQ(caustica::fuzz::checkParse(bytes, path.string()), "") << path;
    EXPECT_EQ(caustica::fuzz::checkFile(path.string(), bytes), "") << path;
}

INSTANTIATE_TEST_SUITE_P(Saved, Corpus, ::testing::ValuesIn(corpusFiles()),
                         [](const ::testing::TestParamInfo<std::string>& info) { return caustica::test::caseName(info.param); });

TEST(CorpusContents, HoldsTheSamplesAndTheHandWrittenScenes) {
    const auto names = corpusFiles();
    EXPECT_GE(names.size(), 30u);
    for (auto& sample : fs::directory_iterator(fs::path(CAUSTICA_SOURCE_DIR) / "samples")) {
        if (sample.path().extension() != ".scene") continue;
        const std::string name = sample.path().filename().string();
        ASSERT_TRUE(std::find(names.begin(), names.end(), name) != names.end()) << name << " is not in the corpus";
        EXPECT_EQ(readBytes(kCorpus / name), readBytes(sample.path())) << name << " differs from samples/";
    }
}

class CorpusSample : public ::testing::TestWithParam<std::string> {};

TEST_P(CorpusSample, SamplesAreValidScenes) {
    const fs::path path = GetParam();
    auto r = caustica::loadSceneFile(path.string());
    EXPECT_TRUE(r.ok()) << path;
}

// The gallery titles each sample by its first comment line; the lines after it say what to look at.
TEST_P(CorpusSample, SamplesOpenWithATitleAndADescription) {
    const fs::path path = GetParam();
    const std::string text = readBytes(path);
    const std::size_t end1 = text.find('\n');
    ASSERT_NE(end1, std::string::npos) << path;
    const std::string title = text.substr(0, end1);
    const std::size_t end2 = text.find('\n', end1 + 1);
    const std::string second = text.substr(end1 + 1, end2 == std::string::npos ? std::string::npos : end2 - end1 - 1);
    EXPECT_EQ(title.rfind("# ", 0), 0u) << path << ": the first line is not a '# ' comment: " << title;
    EXPECT_GT(title.size(), 20u) << path << ": no title: " << title;
    EXPECT_EQ(title.back(), '.') << path << ": the title is not a sentence: " << title;
    EXPECT_EQ(second.rfind("# ", 0), 0u) << path << ": no description after the title: " << second;
}

TEST(CorpusContents, TheGalleryHasSixteenSamplesOrMore) {
    EXPECT_GE(caustica::test::sceneFiles((fs::path(CAUSTICA_SOURCE_DIR) / "samples").string()).size(), 16u);
}

INSTANTIATE_TEST_SUITE_P(CorpusContents, CorpusSample,
                         ::testing::ValuesIn(caustica::test::sceneFiles((fs::path(CAUSTICA_SOURCE_DIR) / "samples").string())),
                         caustica::test::sceneFileName);

// The property checks themselves notice what they are meant to notice.
TEST(CorpusProperties, DiagnosticChecksRejectBadLocations) {
    using caustica::Diagnostic;
    const std::string text = "ab\ncd\n";
    std::vector<Diagnostic> good = {{Diagnostic::Severity::Error, {"f.scene", 2, 3}, "x"},
                                    {Diagnostic::Severity::Error, {"f.scene", 0, 0}, "y"}};
    EXPECT_EQ(caustica::fuzz::checkDiagnostics(good, text, "f.scene"), "");
    EXPECT_NE(caustica::fuzz::checkDiagnostics({{Diagnostic::Severity::Error, {"f.scene", 4, 1}, "x"}}, text, "f.scene"), "");
    EXPECT_NE(caustica::fuzz::checkDiagnostics({{Diagnostic::Severity::Error, {"f.scene", 1, 0}, "x"}}, text, "f.scene"), "");
    EXPECT_NE(caustica::fuzz::checkDiagnostics({{Diagnostic::Severity::Error, {"f.scene", 1, 5}, "x"}}, text, "f.scene"), "");
    EXPECT_NE(caustica::fuzz::checkDiagnostics({{Diagnostic::Severity::Error, {"g.scene", 1, 1}, "x"}}, text, "f.scene"), "");
    EXPECT_NE(caustica::fuzz::checkDiagnostics({{Diagnostic::Severity::Error, {"f.scene", 1, 1}, "a\nb"}}, text, "f.scene"), "");
    EXPECT_NE(caustica::fuzz::checkDiagnostics({{Diagnostic::Severity::Error, {"f.scene", 2, 1}, "x"},
                                                {Diagnostic::Severity::Error, {"f.scene", 1, 1}, "x"}},
                                               text, "f.scene"),
              "");
}

// ---- regressions (each input is also in tests/fuzz/corpus) ------------------------------------

// formatSyntax moves an item that needs the next token (`perturb` without its shape, `material`
// without its name) in front of other items, where it takes the next word: the second format
// differs from the first. Only invalid scenes have such an item. (Fixed in dsl/src/format.cpp:
// such an item now stays at the end of its block.)
TEST(CorpusRegression, FormatterKeepsAnOpenEndedPerturbLast) {
    const std::string text = "object o { sphere { translate 1 0 0 perturb 0.5 } }\n";
    const caustica::SyntaxTree tree = caustica::parseSyntax(text, "t.scene");
    ASSERT_TRUE(tree.ok());
    const std::string once = caustica::formatSyntax(tree);
    EXPECT_EQ(caustica::formatSyntax(caustica::parseSyntax(once, "t.scene")), once);
    expectProperties(text, "open-ended-perturb");
}

TEST(CorpusRegression, FormatterKeepsAnOpenEndedNameLast) {
    const std::string text = "object o { sphere { center 0 0 0 radius 1 } material }\n";
    const caustica::SyntaxTree tree = caustica::parseSyntax(text, "t.scene");
    ASSERT_TRUE(tree.ok());
    const std::string once = caustica::formatSyntax(tree);
    EXPECT_EQ(caustica::formatSyntax(caustica::parseSyntax(once, "t.scene")), once);
    expectProperties(text, "open-ended-name");
}

// Bounds whose extent overflows a double (every value finite, max - min = inf) passed validation;
// makeFrameParams then divided inf by inf and converted the NaN to int (undefined behaviour, which
// clang's UBSan reported at engine/src/pack.cpp:155), and handed the GPU an infinite light texel.
// (Fixed in validation: numbers are limited to single precision.)
TEST(CorpusRegression, BoundsWithAnOverflowingExtent) {
    const std::string text = readBytes(kCorpus / "huge-bounds.scene");
    const caustica::LoadResult r = caustica::parseSceneText(text, "huge-bounds.scene");
    if (r.ok()) {  // (rejected by validation: fixed there)
        const caustica::gpu::FrameParams f = caustica::makeFrameParams(*r.scene);
        EXPECT_TRUE(std::isfinite(f.lightTexel.x) && std::isfinite(f.lightTexel.y) && std::isfinite(f.firstPlaneDepth) &&
                    std::isfinite(f.planeSpacing))
            << "light texel " << f.lightTexel.x << ", planes " << f.firstPlaneDepth << " " << f.planeSpacing;
    }
}

// Values that are finite doubles but overflow float passed validation, and the packed buffers
// handed the shaders inf: an irradiance of 1e300, or a sphere of radius 1e-30 (1/r^2 = 1e60).
// (Fixed in validation; every corpus file is now checked this way.)
class RegressionInput : public ::testing::TestWithParam<const char*> {};

TEST_P(RegressionInput, ValidatedScenesPackToFiniteFloats) {
    const char* name = GetParam();
    const fs::path path = kCorpus / name;
    EXPECT_EQ(caustica::fuzz::checkFile(path.string(), readBytes(path), /*strictFloat=*/true), "") << name;
}

INSTANTIATE_TEST_SUITE_P(CorpusRegression, RegressionInput, ::testing::Values("huge-irradiance.scene", "tiny-radius.scene"),
                         [](const ::testing::TestParamInfo<const char*>& info) { return caustica::test::fileCaseName(info.param); });

}  // namespace
