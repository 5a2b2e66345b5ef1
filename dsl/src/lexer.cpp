#include "caustica/dsl/lexer.hpp"

#include <charconv>
#include <cmath>

#include <fmt/format.h>

namespace caustica {

const char* tokenKindName(TokenKind kind) {
    switch (kind) {
        case TokenKind::Word: return "word";
        case TokenKind::Number: return "number";
        case TokenKind::String: return "string";
        case TokenKind::LBrace: return "'{'";
        case TokenKind::RBrace: return "'}'";
        case TokenKind::End: return "end of file";
    }
    return "token";
}

bool spellsNonFinite(std::string_view spelling) {
    if (!spelling.empty() && (spelling.front() == '+' || spelling.front() == '-')) spelling.remove_prefix(1);
    std::string lower(spelling);
    for (char& c : lower)
        if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
    return lower == "nan" || lower == "inf" || lower == "infinity";
}

namespace {

// Length of the UTF-8 sequence starting at s[i], or 0 when it is not valid UTF-8.
std::size_t utf8Length(std::string_view s, std::size_t i) {
    auto byte = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
    unsigned char c = byte(i);
    if (c < 0x80) return 1;
    std::size_t n;
    std::uint32_t cp;
    if ((c & 0xE0) == 0xC0) { n = 2; cp = c & 0x1F; }
    else if ((c & 0xF0) == 0xE0) { n = 3; cp = c & 0x0F; }
    else if ((c & 0xF8) == 0xF0) { n = 4; cp = c & 0x07; }
    else return 0;
    if (i + n > s.size()) return 0;
    for (std::size_t k = 1; k < n; ++k) {
        if ((byte(i + k) & 0xC0) != 0x80) return 0;
        cp = (cp << 6) | (byte(i + k) & 0x3F);
    }
    // Overlong forms, surrogates and code points past U+10FFFF are not UTF-8.
    if ((n == 2 && cp < 0x80) || (n == 3 && cp < 0x800) || (n == 4 && cp < 0x10000)) return 0;
    if (cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
    return n;
}

bool isWordStart(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
bool isDigit(char c) { return c >= '0' && c <= '9'; }
bool isWordChar(char c) { return isWordStart(c) || isDigit(c) || c == '-'; }

class Lexer {
public:
    Lexer(std::string_view text, const std::string& filename) : s_(text), file_(filename) {}

    TokenList run() {
        TokenList out;
        while (true) {
            skipSpaceAndComments();
            if (i_ >= s_.size()) break;
            FileLoc loc = here();
            char c = s_[i_];
            if (c == '{' || c == '}') {
                out.tokens.push_back({c == '{' ? TokenKind::LBrace : TokenKind::RBrace, std::string(1, c), 0.0, loc});
                advance(1);
            } else if (isWordStart(c)) {
                std::size_t start = i_;
                while (i_ < s_.size() && isWordChar(s_[i_])) advance(1);
                out.tokens.push_back({TokenKind::Word, std::string(s_.substr(start, i_ - start)), 0.0, loc});
            } else if (isDigit(c) || c == '.' || c == '+' || c == '-') {
                lexNumber(out, loc);
            } else if (c == '"') {
                lexString(out, loc);
            } else {
                // One error for a run of characters that cannot start a token.
                std::size_t start = i_;
                std::size_t n = utf8Length(s_, i_);
                advance(n == 0 ? 1 : n);
                std::string shown = printable(s_.substr(start, n == 0 ? 1 : n));
                error(out, loc, fmt::format("unexpected character {}", shown));
                while (i_ < s_.size() && !startsToken(s_[i_]) && !isSpace(s_[i_]) && s_[i_] != '#') {
                    std::size_t m = utf8Length(s_, i_);
                    advance(m == 0 ? 1 : m);
                }
            }
        }
        out.tokens.push_back({TokenKind::End, "", 0.0, here()});
        return out;
    }

private:
    static bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }
    static bool startsToken(char c) {
        return c == '{' || c == '}' || c == '"' || isWordStart(c) || isDigit(c) || c == '.' || c == '+' || c == '-';
    }

    static std::string printable(std::string_view ch) {
        if (ch.size() == 1) {
            unsigned char c = static_cast<unsigned char>(ch[0]);
            if (c < 0x20 || c == 0x7F || c >= 0x80) return fmt::format("(byte 0x{:02X})", c);
        }
        return fmt::format("'{}'", ch);
    }

    FileLoc here() const { return {file_, line_, column_}; }

    // Moves over n bytes that form one character (or one byte of a newline).
    void advance(std::size_t n) {
        for (std::size_t k = 0; k < n && i_ < s_.size(); ++k) {
            if (s_[i_] == '\n') {
                ++line_;
                column_ = 1;
                ++i_;
                return;
            }
            ++i_;
        }
        ++column_;
    }

    void skipSpaceAndComments() {
        while (i_ < s_.size()) {
            char c = s_[i_];
            if (isSpace(c)) {
                advance(1);
            } else if (c == '#') {
                while (i_ < s_.size() && s_[i_] != '\n') {
                    std::size_t n = utf8Length(s_, i_);
                    advance(n == 0 ? 1 : n);
                }
            } else {
                break;
            }
        }
    }

    void lexNumber(TokenList& out, const FileLoc& loc) {
        std::size_t start = i_;
        std::size_t j = i_;
        if (s_[j] == '+' || s_[j] == '-') ++j;
        std::size_t digits = 0;
        while (j < s_.size() && isDigit(s_[j])) ++j, ++digits;
        if (j < s_.size() && s_[j] == '.') {
            ++j;
            while (j < s_.size() && isDigit(s_[j])) ++j, ++digits;
        }
        bool good = digits > 0;
        if (good && j < s_.size() && (s_[j] == 'e' || s_[j] == 'E')) {
            std::size_t k = j + 1;
            if (k < s_.size() && (s_[k] == '+' || s_[k] == '-')) ++k;
            std::size_t expDigits = 0;
            while (k < s_.size() && isDigit(s_[k])) ++k, ++expDigits;
            if (expDigits == 0) good = false;
            j = k;
        }
        // A number runs into letters or further dots: the whole run is one malformed token.
        std::size_t end = j;
        // ("1-2" and "1+2" are not numbers either.)
        while (end < s_.size() && (isWordChar(s_[end]) || s_[end] == '.' || s_[end] == '+')) ++end;
        if (end != j) good = false;
        std::string spelling(s_.substr(start, end - start));
        advanceTo(end);
        if (!good) {
            if (digits == 0 && (spelling == "-" || spelling == "+" || spelling == "."))
                error(out, loc, fmt::format("unexpected character '{}'", spelling));
            else if (spellsNonFinite(spelling))  // -inf: a word as nan and inf are, for the validator to place
                out.tokens.push_back({TokenKind::Word, spelling, 0.0, loc});
            else
                error(out, loc, fmt::format("malformed number '{}'", shorten(spelling)));
            return;
        }
        const char* first = spelling.data();
        const char* last = spelling.data() + spelling.size();
        if (*first == '+') ++first;
        double value = 0.0;
        auto result = std::from_chars(first, last, value);
        if (result.ec == std::errc::result_out_of_range || !std::isfinite(value)) {
            // Underflow reads as zero; overflow is an error (it would become infinity).
            bool underflow = false;
            {
                std::size_t e = spelling.find_first_of("eE");
                underflow = e != std::string::npos && spelling.find('-', e) != std::string::npos;
            }
            if (!underflow) {
                error(out, loc, fmt::format("number '{}' is out of range", shorten(spelling)));
                return;
            }
            value = 0.0;
        } else if (result.ec != std::errc() || result.ptr != last) {
            error(out, loc, fmt::format("malformed number '{}'", shorten(spelling)));
            return;
        }
        out.tokens.push_back({TokenKind::Number, spelling, value, loc});
    }

    // At '"': the characters up to the closing '"' on the same line. Without one, the rest of the
    // line is the unterminated string's (so that what follows is not read as tokens), and it is
    // still a string token, so that its keyword does not report it again.
    void lexString(TokenList& out, const FileLoc& loc) {
        advance(1);
        std::size_t start = i_;
        while (i_ < s_.size() && s_[i_] != '"' && s_[i_] != '\n') {
            std::size_t n = utf8Length(s_, i_);
            advance(n == 0 ? 1 : n);
        }
        std::string text(s_.substr(start, i_ - start));
        const bool closed = i_ < s_.size() && s_[i_] == '"';
        if (closed) advance(1);
        else error(out, loc, "unterminated string: it needs its closing '\"' on the same line");
        if (!closed && !text.empty() && text.back() == '\r') text.pop_back();  // a CRLF line's end
        out.tokens.push_back({TokenKind::String, std::move(text), 0.0, loc, !closed});
    }

    static std::string shorten(const std::string& s) {
        return s.size() <= 40 ? s : s.substr(0, 37) + "...";
    }

    void advanceTo(std::size_t end) {
        while (i_ < end) advance(1);
    }

    void error(TokenList& out, const FileLoc& loc, std::string message) {
        out.diagnostics.push_back({Diagnostic::Severity::Error, loc, std::move(message)});
    }

    std::string_view s_;
    std::string file_;
    std::size_t i_ = 0;
    int line_ = 1;
    int column_ = 1;
};

}  // namespace

std::optional<TextProblem> checkText(std::string_view text, const std::string& filename) {
    int line = 1, column = 1;
    for (std::size_t i = 0; i < text.size();) {
        if (text[i] == '\0') return TextProblem{{filename, line, column}, "not a text file (NUL byte)"};
        std::size_t n = utf8Length(text, i);
        if (n == 0) return TextProblem{{filename, line, column}, "not a text file (invalid UTF-8)"};
        if (text[i] == '\n') {
            ++line;
            column = 1;
        } else {
            ++column;
        }
        i += n;
    }
    return std::nullopt;
}

TokenList tokenize(std::string_view text, const std::string& filename) {
    if (auto problem = checkText(text, filename)) {
        TokenList out;
        out.diagnostics.push_back({Diagnostic::Severity::Error, problem->loc, problem->message});
        out.tokens.push_back({TokenKind::End, "", 0.0, {filename, 1, 1}});
        return out;
    }
    return Lexer(text, filename).run();
}

}  // namespace caustica
