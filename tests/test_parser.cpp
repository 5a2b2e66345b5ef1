// Stage 2 of the scene language: the syntax tree, its locations, and the parser's errors.
#include <gtest/gtest.h>

#include <caustica/dsl/ast.hpp>
#include <caustica/dsl/parser.hpp>

using namespace caustica;

namespace {

std::vector<std::string> syntaxErrors(std::string_view text) {
    std::vector<std::string> out;
    for (auto& d : parseSyntax(text, "t.scene").diagnostics) out.push_back(d.str());
    return out;
}

std::vector<std::string> allDiagnostics(std::string_view text) {
    std::vector<std::string> out;
    for (auto& d : parseSceneText(text, "t.scene").diagnostics) out.push_back(d.str());
    return out;
}

}  // namespace

TEST(Parser, TreeWithLocations) {
    SyntaxTree t = parseSyntax(
        "material glass { ior 1.5 }\n"
        "object lens {\n"
        "  material glass\n"
        "  sphere { center 0 0.5 0 radius 1\n"
        "    perturb -0.5 ellipsoid { center 0 0 0 radii 1 2 3 } }\n"
        "  rotate 0 1 0 25\n"
        "}\n",
        "t.scene");
    ASSERT_TRUE(t.ok());
    ASSERT_EQ(t.items.size(), 2u);
    const SyntaxItem& mat = t.items[0];
    EXPECT_EQ(mat.keyword, "material");
    ASSERT_EQ(mat.args.size(), 1u);
    EXPECT_TRUE(mat.args[0].isWord);
    EXPECT_EQ(mat.args[0].text, "glass");
    EXPECT_EQ(mat.args[0].loc.column, 10);
    EXPECT_TRUE(mat.hasBlock);
    EXPECT_EQ(mat.blockLoc.column, 16);
    ASSERT_EQ(mat.children.size(), 1u);
    EXPECT_EQ(mat.children[0].keyword, "ior");
    EXPECT_EQ(mat.children[0].args[0].number, 1.5);

    const SyntaxItem& obj = t.items[1];
    EXPECT_EQ(obj.loc.line, 2);
    ASSERT_EQ(obj.children.size(), 3u);
    EXPECT_EQ(obj.children[0].keyword, "material");
    EXPECT_EQ(obj.children[0].args[0].text, "glass");
    const SyntaxItem& sphere = obj.children[1];
    EXPECT_EQ(sphere.keyword, "sphere");
    EXPECT_EQ(sphere.loc.line, 4);
    EXPECT_EQ(sphere.loc.column, 3);
    ASSERT_EQ(sphere.children.size(), 3u);
    EXPECT_EQ(sphere.children[0].keyword, "center");
    EXPECT_EQ(sphere.children[0].args.size(), 3u);
    const SyntaxItem& perturb = sphere.children[2];
    EXPECT_EQ(perturb.keyword, "perturb");
    EXPECT_EQ(perturb.loc.line, 5);
    EXPECT_EQ(perturb.loc.column, 5);
    ASSERT_EQ(perturb.args.size(), 1u);
    EXPECT_EQ(perturb.args[0].number, -0.5);
    EXPECT_FALSE(perturb.hasBlock);
    ASSERT_EQ(perturb.nested.size(), 1u);
    EXPECT_EQ(perturb.nested[0].keyword, "ellipsoid");
    EXPECT_EQ(perturb.nested[0].children.size(), 2u);
    EXPECT_EQ(obj.children[2].keyword, "rotate");
    EXPECT_EQ(obj.children[2].args.size(), 4u);
}

TEST(Parser, UnterminatedBlockIsReportedAtItsBrace) {
    EXPECT_EQ(syntaxErrors("render { width 640\n\nobject a {\n  material m\n"),
              (std::vector<std::string>{"t.scene:1:8: error: unterminated block '{' opened here",
                                        "t.scene:3:10: error: unterminated block '{' opened here"}));
}

TEST(Parser, StrayClosingBrace) {
    EXPECT_EQ(syntaxErrors("render { width 640 } }\n"),
              std::vector<std::string>{"t.scene:1:22: error: stray '}' with no block to close"});
}

TEST(Parser, NumberWhereAKeywordBelongs) {
    EXPECT_EQ(syntaxErrors("render { 640 width 640 }"),
              std::vector<std::string>{"t.scene:1:10: error: expected a keyword, got number '640'"});
}

TEST(Parser, BlockWithoutKeyword) {
    EXPECT_EQ(syntaxErrors("\n { width 640 }"),
              std::vector<std::string>{"t.scene:2:2: error: expected a keyword before '{'"});
}

TEST(Parser, DeepNestingIsAnErrorNotACrash) {
    std::string text;
    for (int i = 0; i < 100000; ++i) text += "union {";
    for (int i = 0; i < 100000; ++i) text += "}";
    auto errors = syntaxErrors(text);
    ASSERT_EQ(errors.size(), 1u);
    EXPECT_EQ(errors[0], "t.scene:1:231: error: blocks nest deeper than 32 levels");
    // Unbalanced deep nesting too.
    std::string open(50000, '{');
    EXPECT_FALSE(parseSceneText(open, "t.scene").ok());
}

TEST(Parser, DeepTreeInAnObject) {
    std::string text = "light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial m { }\nobject o { material m ";
    for (int i = 0; i < 40; ++i) text += "union { ";
    text += "sphere { center 0 0 0 radius 1 }";
    for (int i = 0; i < 40; ++i) text += " }";
    text += " }\n";
    auto r = parseSceneText(text, "t.scene");
    EXPECT_FALSE(r.ok());
    ASSERT_FALSE(r.diagnostics.empty());
    EXPECT_EQ(r.diagnostics[0].message, "blocks nest deeper than 32 levels");
}

TEST(Parser, EmptyFileParsesToNothing) {
    SyntaxTree t = parseSyntax("", "t.scene");
    EXPECT_TRUE(t.ok());
    EXPECT_TRUE(t.items.empty());
    // ...and is not a valid scene: there is no light.
    EXPECT_EQ(allDiagnostics(""), std::vector<std::string>{"t.scene: error: scene has no light"});
    EXPECT_EQ(allDiagnostics("  # only a comment\n"), std::vector<std::string>{"t.scene: error: scene has no light"});
}

TEST(Parser, PerturbWithoutShape) {
    EXPECT_EQ(allDiagnostics("light { direction 0 -1 -1 irradiance 1 1 1 }\n"
                             "material m { }\n"
                             "object o { material m\n"
                             "  sphere { center 0 0 0 radius 1 perturb 0.5 }\n"
                             "}\n"),
              std::vector<std::string>{
                  "t.scene:4:34: error: 'perturb' needs a shape, e.g. 'perturb 0.5 sphere { center 0 0 0 radius 1 }'"});
}

TEST(Parser, NestedPerturbation) {
    EXPECT_EQ(allDiagnostics("light { direction 0 -1 -1 irradiance 1 1 1 }\n"
                             "material m { }\n"
                             "object o { material m\n"
                             "  sphere { center 0 0 0 radius 1\n"
                             "    perturb 0.5 sphere { center 0 0 0 radius 1 perturb 1 plane { point 0 0 0 normal 0 1 0 } } }\n"
                             "}\n"),
              std::vector<std::string>{"t.scene:5:48: error: a perturbation cannot itself be perturbed"});
}

TEST(Parser, ManyErrorsAreCappedAtTwenty) {
    std::string text;
    for (int i = 0; i < 100; ++i) text += "bogus { }\n";
    auto r = parseSceneText(text, "t.scene");
    ASSERT_EQ(r.diagnostics.size(), 21u);
    EXPECT_EQ(r.diagnostics[0].str(), "t.scene:1:1: error: unknown keyword 'bogus' at the top level");
    EXPECT_EQ(r.diagnostics[19].str(), "t.scene:20:1: error: unknown keyword 'bogus' at the top level");
    EXPECT_EQ(r.diagnostics[20].str(), "t.scene: error: too many errors (101); only the first 20 are shown");
}

TEST(Parser, GarbageNeverCrashes) {
    unsigned state = 99;
    for (int round = 0; round < 200; ++round) {
        std::string text;
        int n = 1 + static_cast<int>(state % 400);
        for (int i = 0; i < n; ++i) {
            state = state * 1664525u + 1013904223u;
            static const char* pieces[] = {"{", "}", " object ", " material ", " m ", " sphere ", " union ",
                                           " subtract ", " perturb ", " 1 ", " -2.5 ", " center ", " radius ",
                                           "\n", " light ", " direction ", " frame ", " camera ", " 1e308 ",
                                           " scale ", " rotate ", " 0 ", "#", " plane ", " quadric ", " xx "};
            text += pieces[(state >> 8) % (sizeof pieces / sizeof *pieces)];
        }
        LoadResult r = parseSceneText(text, "g.scene");
        EXPECT_TRUE(r.ok() || hasErrors(r.diagnostics));
    }
}
