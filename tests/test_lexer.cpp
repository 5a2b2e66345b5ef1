// Stage 1 of the scene language: tokens, their locations and the tokenizer's errors.
#include <gtest/gtest.h>

#include <caustica/dsl/lexer.hpp>

using namespace caustica;

namespace {

std::vector<std::string> lexErrors(std::string_view text) {
    std::vector<std::string> out;
    for (auto& d : tokenize(text, "t.scene").diagnostics) out.push_back(d.str());
    return out;
}

}  // namespace

TEST(Lexer, WordsBracesAndNumbersWithLocations) {
    TokenList t = tokenize("render {\n  width 640 }", "t.scene");
    ASSERT_TRUE(t.diagnostics.empty());
    ASSERT_EQ(t.tokens.size(), 6u);
    EXPECT_EQ(t.tokens[0].kind, TokenKind::Word);
    EXPECT_EQ(t.tokens[0].text, "render");
    EXPECT_EQ(t.tokens[0].loc.line, 1);
    EXPECT_EQ(t.tokens[0].loc.column, 1);
    EXPECT_EQ(t.tokens[1].kind, TokenKind::LBrace);
    EXPECT_EQ(t.tokens[1].loc.column, 8);
    EXPECT_EQ(t.tokens[2].text, "width");
    EXPECT_EQ(t.tokens[2].loc.line, 2);
    EXPECT_EQ(t.tokens[2].loc.column, 3);
    EXPECT_EQ(t.tokens[3].kind, TokenKind::Number);
    EXPECT_EQ(t.tokens[3].number, 640.0);
    EXPECT_EQ(t.tokens[3].loc.column, 9);
    EXPECT_EQ(t.tokens[4].kind, TokenKind::RBrace);
    EXPECT_EQ(t.tokens[5].kind, TokenKind::End);
    EXPECT_EQ(t.tokens[5].loc.file, "t.scene");
}

TEST(Lexer, NumberForms) {
    TokenList t = tokenize("-0.25 1e3 .5 5. +2 1E-2 -3e+1 0007 light_scale max-gain", "t.scene");
    ASSERT_TRUE(t.diagnostics.empty());
    std::vector<double> expect = {-0.25, 1000.0, 0.5, 5.0, 2.0, 0.01, -30.0, 7.0};
    for (std::size_t i = 0; i < expect.size(); ++i) {
        EXPECT_EQ(t.tokens[i].kind, TokenKind::Number) << i;
        EXPECT_EQ(t.tokens[i].number, expect[i]) << i;
    }
    EXPECT_EQ(t.tokens[8].kind, TokenKind::Word);
    EXPECT_EQ(t.tokens[8].text, "light_scale");
    EXPECT_EQ(t.tokens[9].text, "max-gain");
    EXPECT_EQ(t.tokens[1].text, "1e3");  // spelling kept
}

TEST(Lexer, CommentsRunToTheEndOfTheLine) {
    TokenList t = tokenize("# a comment { } 1 2\nfov # more\n  40", "t.scene");
    ASSERT_TRUE(t.diagnostics.empty());
    ASSERT_EQ(t.tokens.size(), 3u);
    EXPECT_EQ(t.tokens[0].text, "fov");
    EXPECT_EQ(t.tokens[0].loc.line, 2);
    EXPECT_EQ(t.tokens[1].number, 40.0);
    EXPECT_EQ(t.tokens[1].loc.line, 3);
    EXPECT_EQ(t.tokens[1].loc.column, 3);
}

TEST(Lexer, ColumnsCountCharactersNotBytes) {
    // "é" is two bytes in UTF-8 but one column.
    TokenList t = tokenize("# é\nsphere # éé\n   é x", "t.scene");
    ASSERT_EQ(t.diagnostics.size(), 1u);
    EXPECT_EQ(t.diagnostics[0].str(), "t.scene:3:4: error: unexpected character 'é'");
    EXPECT_EQ(t.tokens[1].text, "x");
    EXPECT_EQ(t.tokens[1].loc.column, 6);
}

TEST(Lexer, EmptyInput) {
    TokenList t = tokenize("", "t.scene");
    EXPECT_TRUE(t.diagnostics.empty());
    ASSERT_EQ(t.tokens.size(), 1u);
    EXPECT_EQ(t.tokens[0].kind, TokenKind::End);
}

TEST(Lexer, MalformedNumber) {
    EXPECT_EQ(lexErrors("radius 1.5x"), std::vector<std::string>{"t.scene:1:8: error: malformed number '1.5x'"});
    EXPECT_EQ(lexErrors("radius 1e"), std::vector<std::string>{"t.scene:1:8: error: malformed number '1e'"});
    EXPECT_EQ(lexErrors("radius 1.2.3"), std::vector<std::string>{"t.scene:1:8: error: malformed number '1.2.3'"});
    EXPECT_EQ(lexErrors("a 1-2"), std::vector<std::string>{"t.scene:1:3: error: malformed number '1-2'"});
}

TEST(Lexer, NumberOutOfRange) {
    EXPECT_EQ(lexErrors("\n  radius 1e999"),
              std::vector<std::string>{"t.scene:2:10: error: number '1e999' is out of range"});
    EXPECT_EQ(lexErrors("radius -1e400"),
              std::vector<std::string>{"t.scene:1:8: error: number '-1e400' is out of range"});
    // Underflow reads as zero, which the validator then judges.
    TokenList t = tokenize("1e-400", "t.scene");
    EXPECT_TRUE(t.diagnostics.empty());
    EXPECT_EQ(t.tokens[0].number, 0.0);
}

TEST(Lexer, NoInfinityOrNanSpellings) {
    // They lex as words, which the parser rejects where a number is needed.
    TokenList t = tokenize("inf nan", "t.scene");
    EXPECT_EQ(t.tokens[0].kind, TokenKind::Word);
    EXPECT_EQ(t.tokens[1].kind, TokenKind::Word);
}

TEST(Lexer, UnexpectedCharacter) {
    EXPECT_EQ(lexErrors("fov 40 @@@ 3"), std::vector<std::string>{"t.scene:1:8: error: unexpected character '@'"});
    EXPECT_EQ(lexErrors("a\x01"), std::vector<std::string>{"t.scene:1:2: error: unexpected character (byte 0x01)"});
    EXPECT_EQ(lexErrors("a - b"), std::vector<std::string>{"t.scene:1:3: error: unexpected character '-'"});
}

TEST(Lexer, NulByteIsNotText) {
    std::string text = "render {\n  wi";
    text += '\0';
    text += "dth }";
    EXPECT_EQ(lexErrors(text), std::vector<std::string>{"t.scene:2:5: error: not a text file (NUL byte)"});
}

TEST(Lexer, InvalidUtf8IsNotText) {
    EXPECT_EQ(lexErrors("# caf\xe9\n"), std::vector<std::string>{"t.scene:1:6: error: not a text file (invalid UTF-8)"});
    // Overlong encoding of '/' and a lone continuation byte.
    EXPECT_EQ(lexErrors("\xc0\xaf"), std::vector<std::string>{"t.scene:1:1: error: not a text file (invalid UTF-8)"});
    EXPECT_EQ(lexErrors("ab\x80"), std::vector<std::string>{"t.scene:1:3: error: not a text file (invalid UTF-8)"});
}

TEST(Lexer, GarbageNeverCrashes) {
    std::string garbage;
    unsigned state = 12345;
    for (int i = 0; i < 200000; ++i) {
        state = state * 1103515245u + 12345u;
        char c = static_cast<char>(" {}#\n.-+eE0123456789abcxyz@!\t"[(state >> 16) % 30]);
        garbage += c;
    }
    TokenList t = tokenize(garbage, "g.scene");
    EXPECT_EQ(t.tokens.back().kind, TokenKind::End);
}

TEST(Lexer, SignedInfinityOrNanIsAWordToo) {
    // Not a malformed number: the validator says where a number must be finite.
    TokenList t = tokenize("-inf +NaN -infinity -1", "t.scene");
    EXPECT_TRUE(t.diagnostics.empty());
    ASSERT_EQ(t.tokens.size(), 5u);
    for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(t.tokens[i].kind, TokenKind::Word) << t.tokens[i].text;
    EXPECT_EQ(t.tokens[0].text, "-inf");
    EXPECT_EQ(t.tokens[3].kind, TokenKind::Number);
    EXPECT_TRUE(spellsNonFinite("Inf") && spellsNonFinite("-nan") && !spellsNonFinite("info") && !spellsNonFinite("-"));
}
