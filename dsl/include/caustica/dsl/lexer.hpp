// Stage 1 of the scene language: bytes -> tokens with locations.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "caustica/dsl/diagnostics.hpp"

namespace caustica {

enum class TokenKind { Word, Number, String, LBrace, RBrace, End };

struct Token {
    TokenKind kind = TokenKind::End;
    std::string text;     // the spelling as written (strings: what is between the quotes)
    double number = 0.0;  // for numbers
    FileLoc loc;
    bool unterminated = false;  // a string without its closing quote (the lexer reported it)
};

struct TokenList {
    std::vector<Token> tokens;  // always ends with one End token
    std::vector<Diagnostic> diagnostics;
};

// Checks that `text` is text: no NUL bytes and valid UTF-8. Returns the location of the first
// offending byte and why, or nothing when it is text.
struct TextProblem {
    FileLoc loc;
    std::string message;  // "not a text file (NUL byte)" / "not a text file (invalid UTF-8)"
};
std::optional<TextProblem> checkText(std::string_view text, const std::string& filename);

// Words are [A-Za-z_][A-Za-z0-9_-]*; numbers are decimal with an optional sign, fraction and
// exponent; strings are `"..."` on one line, without escapes (they hold no `"` and no line
// break); `#` starts a comment that runs to the end of the line. Columns count characters. A
// signed nan or inf (-inf) is a word too, as the unsigned ones are: the parser keeps such words
// where numbers go and the validator says that numbers must be finite.
TokenList tokenize(std::string_view text, const std::string& filename);

const char* tokenKindName(TokenKind kind);

// Whether `spelling` names a number that is not finite (nan, inf, infinity in any case, with an
// optional sign): the language has no such numbers, and says so where one is written.
bool spellsNonFinite(std::string_view spelling);

}  // namespace caustica
