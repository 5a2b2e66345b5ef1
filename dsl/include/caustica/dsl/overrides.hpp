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

// A render setting given by a command-line option of its own (`--width 0`): checked as applyOverride
// checks it, but the std::invalid_argument names the option as the user typed it
// ("--width 0: 'width' must be a whole number from 1 to 8192, got 0").
void applyOptionOverride(Scene& scene, const std::string& option, const std::string& key, int value);

}  // namespace caustica
