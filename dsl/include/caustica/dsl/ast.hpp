// Stage 2 of the scene language: tokens -> syntax tree with locations.
//
// The grammar is uniform:  item := WORD name? (number | string)* [SHAPE-item if perturb] ['{' item* '}']
// Only `object`, `mesh`, `material`, `frame` and `quality` take a name after the keyword; `perturb` takes a factor
// followed by one nested shape item. Which keywords are allowed where is the validator's business,
// so the syntax tree can hold (and the formatter can print) anything that is well-formed.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "caustica/dsl/diagnostics.hpp"

namespace caustica {

struct SyntaxValue {
    bool isWord = false;
    double number = 0.0;
    std::string text;  // spelling (words: the name; strings: what is between the quotes)
    FileLoc loc;
    bool isString = false;  // a string literal, `"models/table.glb"`
};

struct SyntaxItem {
    std::string keyword;
    FileLoc loc;
    std::vector<SyntaxValue> args;  // names, numbers and strings after the keyword, in order
    // The nested shape of `perturb F SHAPE { ... }` (one element), otherwise empty.
    std::vector<SyntaxItem> nested;
    bool hasBlock = false;
    FileLoc blockLoc;                 // the '{'
    std::vector<SyntaxItem> children; // items inside the block
    bool skipped = false;             // block nested too deep: its contents were not parsed
};

struct SyntaxTree {
    std::string filename;
    std::vector<SyntaxItem> items;
    std::vector<Diagnostic> diagnostics;  // tokenizer and parser errors
    bool isText = true;                   // false: the input was not text and nothing was parsed
    // What relative paths in the scene (a mesh's `file`) are resolved against: the scene file's
    // directory (sceneDirectory); empty for text that is no file: the current directory.
    std::string directory;
    bool ok() const { return !hasErrors(diagnostics); }
};

// The directory of a scene file, for SyntaxTree::directory ("" for a file in the current directory).
std::string sceneDirectory(const std::string& path);

// Blocks nest at most this deep; deeper input is an error, not a stack overflow.
inline constexpr int kMaxNesting = 32;

SyntaxTree parseSyntax(std::string_view text, const std::string& filename);

}  // namespace caustica
