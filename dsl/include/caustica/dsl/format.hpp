// The canonical form of a scene: fixed order of statements and parameters, two-space indent,
// numbers printed with the fewest digits that read back to the same double, comments dropped.
#pragma once

#include <string>
#include <string_view>

#include "caustica/dsl/ast.hpp"

namespace caustica {

std::string formatSyntax(const SyntaxTree& tree);
// Parses and validates `text`, then formats it; throws SceneError when the scene has errors.
std::string formatSceneText(std::string_view text, const std::string& filename);
// The shortest decimal spelling of `value` that parses back to exactly `value`.
std::string formatNumber(double value);

}  // namespace caustica
