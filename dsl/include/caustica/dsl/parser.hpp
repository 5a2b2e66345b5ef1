// The scene language's entry points: text or file -> validated scene model (stage 3).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "caustica/dsl/ast.hpp"
#include "caustica/dsl/diagnostics.hpp"
#include "caustica/dsl/scene.hpp"

namespace caustica {

struct LoadResult {
    std::optional<Scene> scene;            // present when there were no errors
    std::vector<Diagnostic> diagnostics;   // errors and warnings, in file order
    bool ok() const { return scene.has_value(); }
};

// Files larger than this are refused ("file too large").
inline constexpr std::size_t kMaxSceneFileBytes = 16u << 20;

// Validates a syntax tree and builds the scene model. `tree.diagnostics` are included.
LoadResult buildScene(const SyntaxTree& tree);

// `filename` names the text in diagnostics, and its directory is where the text's relative paths
// (a mesh's `file`) are resolved: a bare name, the current directory.
LoadResult parseSceneText(std::string_view text, const std::string& filename);
LoadResult loadSceneFile(const std::string& path);

// Throwing conveniences: SceneError on any error (warnings are dropped).
Scene parseScene(std::string_view text, const std::string& filename);
Scene loadScene(const std::string& path);

// Reads a scene file's bytes; on failure returns false and sets `error` to
// "cannot open 'x.scene': No such file or directory" (or similar).
bool readSceneFile(const std::string& path, std::string& bytes, std::string& error);

}  // namespace caustica
