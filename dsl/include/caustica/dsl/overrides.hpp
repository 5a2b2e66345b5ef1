// `--set key=value` overrides of render settings, checked like the scene file's own values.
#pragma once

#include <string>
#include <vector>

#include "caustica/dsl/scene.hpp"

namespace caustica {

// Keys accepted by applyOverride: width, height, slices, filter, light_scale, max_gain, gather, deposits.
const std::vector<std::string>& overrideKeys();

// Throws std::invalid_argument naming the key and the allowed range when the key is unknown or the
// value is not a number in range; `scene` is unchanged then.
void applyOverride(Scene& scene, const std::string& key, const std::string& value);
// "key=value" form.
void applyOverride(Scene& scene, const std::string& assignment);

}  // namespace caustica
