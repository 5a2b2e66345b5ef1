#include <filesystem>

#include <fmt/format.h>

#include "caustica/dsl/ast.hpp"
#include "caustica/dsl/lexer.hpp"

namespace caustica {

namespace {

// Keywords followed by one name.
bool takesName(const std::string& keyword) {
    return keyword == "object" || keyword == "mesh" || keyword == "material" || keyword == "frame" ||
           keyword == "quality";
}

// At most 40 bytes of `text`, cut between characters.
std::string shortened(const std::string& text) {
    if (text.size() <= 40) return text;
    std::size_t end = 37;
    while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0) == 0x80) --end;
    return text.substr(0, end) + "...";
}

class SyntaxParser {
public:
    SyntaxParser(std::vector<Token> tokens, DiagnosticSink& sink) : t_(std::move(tokens)), sink_(sink) {}

    std::vector<SyntaxItem> parseFile() {
        std::vector<SyntaxItem> items;
        while (peek().kind != TokenKind::End) {
            if (peek().kind == TokenKind::RBrace) {
                sink_.error(peek().loc, "stray '}' with no block to close");
                next();
                continue;
            }
            parseItemInto(items, 0);
        }
        return items;
    }

private:
    const Token& peek() const { return t_[pos_]; }
    const Token& next() {
        const Token& t = t_[pos_];
        if (pos_ + 1 < t_.size()) ++pos_;
        return t;
    }

    // One item at the current position (which is not '}' or the end).
    void parseItemInto(std::vector<SyntaxItem>& items, int depth) {
        const Token& first = peek();
        if (first.kind == TokenKind::Number || first.kind == TokenKind::String) {
            if (!first.unterminated)  // (the lexer has said what is wrong with it)
                sink_.error(first.loc, first.kind == TokenKind::Number
                                       ? fmt::format("expected a keyword, got number '{}'", first.text)
                                       : fmt::format("expected a keyword, got string \"{}\"", shortened(first.text)));
            while (peek().kind == TokenKind::Number || peek().kind == TokenKind::String) next();
            return;
        }
        if (first.kind == TokenKind::LBrace) {
            // A block with no keyword: keep its contents so that they are still checked.
            sink_.error(first.loc, "expected a keyword before '{'");
            SyntaxItem item;
            item.loc = first.loc;
            parseBlock(item, depth);
            for (auto& child : item.children) items.push_back(std::move(child));
            return;
        }
        SyntaxItem item;
        parseItem(item, depth);
        items.push_back(std::move(item));
    }

    void parseItem(SyntaxItem& item, int depth) {
        const Token& kw = next();
        item.keyword = kw.text;
        item.loc = kw.loc;
        if (takesName(item.keyword) && peek().kind == TokenKind::Word) {
            const Token& name = next();
            item.args.push_back({true, 0.0, name.text, name.loc});
        }
        // A word spelling nan or inf stands where a number would: kept as a word, so that the
        // validator reports it against its keyword rather than as a keyword of its own.
        while (peek().kind == TokenKind::Number || peek().kind == TokenKind::String ||
               (peek().kind == TokenKind::Word && spellsNonFinite(peek().text))) {
            const Token& n = next();
            item.args.push_back({n.kind == TokenKind::Word, n.number, n.text, n.loc, n.kind == TokenKind::String});
        }
        if (item.keyword == "perturb") {
            if (peek().kind == TokenKind::Word) {
                SyntaxItem shape;
                if (depth + 1 >= kMaxNesting) {
                    tooDeep(peek().loc);
                    next();
                    while (peek().kind == TokenKind::Number || peek().kind == TokenKind::String) next();
                    if (peek().kind == TokenKind::LBrace) skipBlock();
                    return;
                }
                parseItem(shape, depth + 1);
                item.nested.push_back(std::move(shape));
            }
            return;  // its block, if any, belongs to the nested shape
        }
        if (peek().kind == TokenKind::LBrace) parseBlock(item, depth);
    }

    // At '{': the block's items up to the matching '}'.
    void parseBlock(SyntaxItem& item, int depth) {
        const Token& open = next();
        item.hasBlock = true;
        item.blockLoc = open.loc;
        if (depth >= kMaxNesting) {
            item.skipped = true;
            tooDeep(open.loc);
            skipBlockBody(open.loc);
            return;
        }
        while (true) {
            const Token& t = peek();
            if (t.kind == TokenKind::RBrace) {
                next();
                return;
            }
            if (t.kind == TokenKind::End) {
                sink_.error(open.loc, "unterminated block '{' opened here");
                return;
            }
            parseItemInto(item.children, depth + 1);
        }
    }

    void tooDeep(const FileLoc& loc) {
        if (reportedDepth_) return;
        reportedDepth_ = true;
        sink_.error(loc, fmt::format("blocks nest deeper than {} levels", kMaxNesting));
    }

    void skipBlock() {
        const Token& open = next();
        skipBlockBody(open.loc);
    }

    // After '{': everything up to the matching '}' (without recursion).
    void skipBlockBody(const FileLoc& openLoc) {
        std::size_t level = 1;
        while (level > 0) {
            const Token& t = next();
            if (t.kind == TokenKind::End) {
                sink_.error(openLoc, "unterminated block '{' opened here");
                return;
            }
            if (t.kind == TokenKind::LBrace) ++level;
            if (t.kind == TokenKind::RBrace) --level;
        }
    }

    std::vector<Token> t_;
    std::size_t pos_ = 0;
    DiagnosticSink& sink_;
    bool reportedDepth_ = false;
};

}  // namespace

std::string sceneDirectory(const std::string& path) { return std::filesystem::path(path).parent_path().string(); }

SyntaxTree parseSyntax(std::string_view text, const std::string& filename) {
    SyntaxTree tree;
    tree.filename = filename;
    TokenList tokens = tokenize(text, filename);
    tree.isText = !checkText(text, filename).has_value();
    DiagnosticSink sink;
    for (auto& d : tokens.diagnostics) sink.add(d);
    SyntaxParser parser(std::move(tokens.tokens), sink);
    tree.items = parser.parseFile();
    tree.diagnostics = sink.finish();
    return tree;
}

}  // namespace caustica
