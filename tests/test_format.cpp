// The canonical form: every sample round-trips to the same scene model, and formatting is idempotent.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <caustica/dsl/format.hpp>
#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>

#include "param_test.hpp"

using namespace caustica;

namespace {

std::vector<std::string> samplePaths() {
    std::vector<std::string> paths;
    for (auto& e : std::filesystem::directory_iterator(std::string(CAUSTICA_SOURCE_DIR) + "/samples"))
        if (e.path().extension() == ".scene") paths.push_back(e.path().string());
    std::sort(paths.begin(), paths.end());
    return paths;
}

std::string readFile(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

void expectSameQuadric(const Quadric& a, const Quadric& b) {
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) EXPECT_EQ(a.m[i][j], b.m[i][j]) << i << "," << j;
}

void expectSameNode(const Node& a, const Node& b) {
    ASSERT_EQ(a.op, b.op);
    ASSERT_EQ(a.children.size(), b.children.size());
    for (std::size_t i = 0; i < a.children.size(); ++i) expectSameNode(a.children[i], b.children[i]);
    if (a.op != NodeOp::Shape) return;
    EXPECT_EQ(a.shape.kind, b.shape.kind);
    expectSameQuadric(a.shape.q, b.shape.q);
    EXPECT_EQ(a.shape.bounded, b.shape.bounded);
    EXPECT_EQ(a.shape.boxMin, b.shape.boxMin);
    EXPECT_EQ(a.shape.boxMax, b.shape.boxMax);
    ASSERT_EQ(a.shape.perturbations.size(), b.shape.perturbations.size());
    for (std::size_t i = 0; i < a.shape.perturbations.size(); ++i) {
        EXPECT_EQ(a.shape.perturbations[i].factor, b.shape.perturbations[i].factor);
        EXPECT_EQ(a.shape.perturbations[i].kind, b.shape.perturbations[i].kind);
        expectSameQuadric(a.shape.perturbations[i].q, b.shape.perturbations[i].q);
    }
}

// Everything but the source locations.
void expectSameScene(const Scene& a, const Scene& b) {
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.render.width, b.render.width);
    EXPECT_EQ(a.render.height, b.render.height);
    EXPECT_EQ(a.render.slices, b.render.slices);
    EXPECT_EQ(a.render.filter, b.render.filter);
    EXPECT_EQ(a.render.lightScale, b.render.lightScale);
    EXPECT_EQ(a.render.maxGain, b.render.maxGain);
    EXPECT_EQ(a.camera.eye, b.camera.eye);
    EXPECT_EQ(a.camera.target, b.camera.target);
    EXPECT_EQ(a.camera.up, b.camera.up);
    EXPECT_EQ(a.camera.fov, b.camera.fov);
    ASSERT_EQ(a.lights.size(), b.lights.size());
    for (std::size_t i = 0; i < a.lights.size(); ++i) {
        EXPECT_EQ(a.lights[i].direction, b.lights[i].direction);
        EXPECT_EQ(a.lights[i].frame, b.lights[i].frame);
        EXPECT_EQ(a.lights[i].irradiance, b.lights[i].irradiance);
    }
    EXPECT_EQ(a.environment, b.environment);
    EXPECT_EQ(a.bounds.min, b.bounds.min);
    EXPECT_EQ(a.bounds.max, b.bounds.max);
    EXPECT_EQ(a.bounds.given, b.bounds.given);
    ASSERT_EQ(a.materials.size(), b.materials.size());
    for (std::size_t i = 0; i < a.materials.size(); ++i) {
        const Material &x = a.materials[i], &y = b.materials[i];
        EXPECT_EQ(x.name, y.name);
        EXPECT_EQ(x.transparent, y.transparent);
        EXPECT_EQ(x.ior, y.ior);
        EXPECT_EQ(x.absorption, y.absorption);
        EXPECT_EQ(x.roughness, y.roughness);
        EXPECT_EQ(x.albedo, y.albedo);
        EXPECT_EQ(x.schlick, y.schlick);
    }
    ASSERT_EQ(a.objects.size(), b.objects.size());
    for (std::size_t i = 0; i < a.objects.size(); ++i) {
        EXPECT_EQ(a.objects[i].name, b.objects[i].name);
        EXPECT_EQ(a.objects[i].material, b.objects[i].material);
        expectSameNode(a.objects[i].root, b.objects[i].root);
    }
}

}  // namespace

TEST(Format, SamplesExist) { EXPECT_GE(samplePaths().size(), 3u); }

namespace {
class RoundTrippedSample : public ::testing::TestWithParam<std::string> {};
}  // namespace

TEST_P(RoundTrippedSample, EverySampleRoundTrips) {
    const std::string& path = GetParam();
    SCOPED_TRACE(path);
    std::string text = readFile(path);
    Scene original = parseScene(text, path);
    std::string formatted = formatSceneText(text, path);
    Scene again = parseScene(formatted, path);
    expectSameScene(original, again);
    // Idempotent.
    EXPECT_EQ(formatSceneText(formatted, path), formatted);
    EXPECT_EQ(formatted.find('#'), std::string::npos);  // comments are dropped
}

INSTANTIATE_TEST_SUITE_P(Format, RoundTrippedSample, ::testing::ValuesIn(samplePaths()), test::sceneFileName);

TEST(Format, CanonicalLayout) {
    std::string text =
        "object o { translate 1 0 0 sphere { radius 0.5 center 0 0 0  # a comment\n"
        "  perturb 0.25 ellipsoid { radii 1 2 3 center 0 0 0 } } material m rotate 0 1 0 90 }\n"
        "material m { schlick 0.5 albedo 0.1 0.2 0.3 }\n"
        "light { irradiance 1 1 1 direction 0 -1 -1 }\n"
        "render { slices 16 width 64 height 48 }\n";
    EXPECT_EQ(formatSceneText(text, "t.scene"),
              "render { width 64 height 48 slices 16 }\n"
              "light { direction 0 -1 -1 irradiance 1 1 1 }\n"
              "\n"
              "material m { albedo 0.1 0.2 0.3 schlick 0.5 }\n"
              "\n"
              "object o {\n"
              "  material m\n"
              "  sphere {\n"
              "    center 0 0 0\n"
              "    radius 0.5\n"
              "    perturb 0.25 ellipsoid { center 0 0 0 radii 1 2 3 }\n"
              "  }\n"
              "  translate 1 0 0\n"
              "  rotate 0 1 0 90\n"
              "}\n");
}

namespace {

struct NumberCase {
    const char* name;
    double value;
};

class Number : public ::testing::TestWithParam<NumberCase> {};

}  // namespace

TEST_P(Number, NumbersRoundTripExactly) {
    const double v = GetParam().value;
    std::string s = formatNumber(v);
    double back = std::strtod(s.c_str(), nullptr);
    EXPECT_EQ(back, v) << s;
    EXPECT_EQ(std::signbit(back), std::signbit(v)) << s;
}

INSTANTIATE_TEST_SUITE_P(Format, Number,
                         ::testing::Values(NumberCase{"OneTenth", 0.1}, NumberCase{"OneThird", 1.0 / 3.0},
                                           NumberCase{"SmallNegative", -2.5e-17}, NumberCase{"Avogadro", 6.02214076e23},
                                           NumberCase{"Huge", 1e300}, NumberCase{"SmallestSubnormal", 5e-324},
                                           NumberCase{"ExactBinaryFraction", 123456789.125},
                                           NumberCase{"NegativeZero", -0.0}, NumberCase{"Zero", 0.0}),
                         test::NamedCase{});

TEST(Format, NumbersRoundTripExactly) {
    EXPECT_EQ(formatNumber(0.35), "0.35");
    EXPECT_EQ(formatNumber(640), "640");
    EXPECT_EQ(formatNumber(-0.25), "-0.25");
    // Spellings in the file are normalised.
    EXPECT_EQ(formatSceneText("light { direction 0 -1.000 -1e0 irradiance +1 1 1 }\nmaterial m { }\n"
                              "object o { material m sphere { center 0 0 0 radius 0.5e1 } }\n",
                              "t.scene"),
              "light { direction 0 -1 -1 irradiance 1 1 1 }\n\nmaterial m { }\n\n"
              "object o {\n  material m\n  sphere { center 0 0 0 radius 5 }\n}\n");
}

TEST(Format, TreesKeepTheirOrder) {
    std::string text = "light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial m { }\n"
                       "object o { material m subtract { sphere { center 0 0 0 radius 1 } union { "
                       "plane { point 0 0 0 normal 0 1 0 } cone { apex 0 0 0 axis 0 1 0 angle 30 } } scale 2 } }\n";
    std::string formatted = formatSceneText(text, "t.scene");
    EXPECT_EQ(formatted,
              "light { direction 0 -1 -1 irradiance 1 1 1 }\n\nmaterial m { }\n\n"
              "object o {\n"
              "  material m\n"
              "  subtract {\n"
              "    sphere { center 0 0 0 radius 1 }\n"
              "    union {\n"
              "      plane { point 0 0 0 normal 0 1 0 }\n"
              "      cone { apex 0 0 0 axis 0 1 0 angle 30 }\n"
              "    }\n"
              "    scale 2\n"
              "  }\n"
              "}\n");
    expectSameScene(parseScene(text, "t.scene"), parseScene(formatted, "t.scene"));
}

TEST(Format, InvalidSceneThrows) {
    EXPECT_THROW(formatSceneText("render { width 0 }", "t.scene"), SceneError);
}

TEST(Format, FormatSyntaxPrintsWhateverIsWellFormed) {
    SyntaxTree t = parseSyntax("object o { bogus 1 2 }  material m { }", "t.scene");
    EXPECT_EQ(formatSyntax(t), "material m { }\n\nobject o { bogus 1 2 }\n");
}

// ---- --set overrides -------------------------------------------------------------------------

TEST(Overrides, SetRenderParameters) {
    Scene s;
    applyOverride(s, "width", "320");
    applyOverride(s, "height=200");
    applyOverride(s, "slices", "64");
    applyOverride(s, "filter", "0");
    applyOverride(s, "light_scale", "0.5");
    applyOverride(s, "max_gain", "4");
    EXPECT_EQ(s.render.width, 320);
    EXPECT_EQ(s.render.height, 200);
    EXPECT_EQ(s.render.slices, 64);
    EXPECT_EQ(s.render.filter, 0.0);
    EXPECT_EQ(s.render.lightScale, 0.5);
    EXPECT_EQ(s.render.maxGain, 4.0);
}

TEST(Overrides, RejectBadValuesWithTheKeyAndRange) {
    Scene s;
    auto message = [&](const std::string& key, const std::string& value) {
        try {
            applyOverride(s, key, value);
        } catch (const std::invalid_argument& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_EQ(message("width", "0"), "--set width=0: 'width' must be a whole number from 1 to 8192, got 0");
    EXPECT_EQ(message("slices", "9000"), "--set slices=9000: 'slices' must be a whole number from 1 to 8192, got 9000");
    EXPECT_EQ(message("height", "12.5"), "--set height=12.5: 'height' must be a whole number from 1 to 8192, got 12.5");
    EXPECT_EQ(message("filter", "abc"), "--set filter=abc: 'abc' is not a number");
    EXPECT_EQ(message("filter", "inf"), "--set filter=inf: 'inf' is not a number");
    EXPECT_EQ(message("width", ""), "--set width=: '' is not a number");
    EXPECT_EQ(message("light_scale", "-1"), "--set light_scale=-1: 'light_scale' must be in (0, 4], got -1");
    EXPECT_EQ(message("widht", "3"),
              "--set widht: unknown key 'widht'; did you mean 'width'? (known keys: width, height, slices, filter, "
              "light_scale, max_gain, gather, deposits, quality, error, budget)");
    EXPECT_EQ(message("gather", "2"), "--set gather=2: 'gather' must be 0 or 1, got 2");
    EXPECT_EQ(message("deposits", "0.5"), "--set deposits=0.5: 'deposits' must be 0 or 1, got 0.5");
    EXPECT_EQ(s.render.width, RenderSettings{}.width);  // unchanged by the failures
    EXPECT_THROW(applyOverride(s, "width"), std::invalid_argument);
}

// `perturb` without its shape and a name keyword without its name would take the following
// word if the formatter moved them in front of it.
namespace {

struct ItemCase {
    const char* name;
    const char* text;
};

class Item : public ::testing::TestWithParam<ItemCase> {};

}  // namespace

TEST_P(Item, ItemsThatTakeTheNextTokenStayLast) {
    const char* text = GetParam().text;
    SyntaxTree t = parseSyntax(text, "t.scene");
    ASSERT_TRUE(t.ok()) << text;
    std::string once = formatSyntax(t);
    EXPECT_EQ(formatSyntax(parseSyntax(once, "t.scene")), once) << text;
}

INSTANTIATE_TEST_SUITE_P(Format, Item,
                         ::testing::Values(ItemCase{"PerturbWithoutItsShape", "object o { sphere { translate 1 0 0 perturb 0.5 } }\n"},
                                           ItemCase{"MaterialWithoutItsName", "object o { sphere { center 0 0 0 radius 1 } material }\n"},
                                           ItemCase{"ObjectWithoutItsName", "bogus { } object\n"}),
                         test::NamedCase{});

TEST(Format, ItemsThatTakeTheNextTokenStayLast) {
    EXPECT_EQ(formatSyntax(parseSyntax("object o { sphere { translate 1 0 0 perturb 0.5 } }", "t.scene")),
              "object o {\n  sphere { translate 1 0 0 perturb 0.5 }\n}\n");
}
