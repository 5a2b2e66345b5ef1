// Shared by the validator and the --set overrides (not installed).
#pragma once

#include <string>
#include <vector>

#include "caustica/dsl/scene.hpp"

namespace caustica::detail {

struct ParamSpec {
    const char* name;
    int count;          // how many numbers
    int altCount = -1;  // another accepted count, or -1
    bool required = false;
    bool isName = false;  // takes one name instead of numbers
    bool isString = false;  // takes one string instead of numbers
};

std::vector<ParamSpec> renderSpecs();
// The parameters of a block: render, camera, light, environment, bounds, material, object (its
// `material`), mesh (`file`, `material`) and every shape keyword; empty for any other keyword.
std::vector<ParamSpec> blockSpecs(const std::string& keyword);
// translate (3 numbers), rotate (4) or scale (1 or 3); they may repeat, unlike parameters.
ParamSpec transformSpec(const std::string& keyword);
bool isShapeKeyword(const std::string& keyword);
bool isTreeKeyword(const std::string& keyword);

// Sets render parameter `key` (one of overrideKeys()) to `value` when it is in range and returns "";
// otherwise returns the message "'width' must be ..., got <spelling>" and leaves `r` unchanged.
std::string applyRenderValue(RenderSettings& r, const std::string& key, double value, const std::string& spelling);
// Sets render.autoQuality from the name of `quality` (auto or fixed) and returns ""; otherwise the message.
std::string applyQualityName(RenderSettings& r, const std::string& name);

}  // namespace caustica::detail
