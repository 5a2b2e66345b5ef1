#include "caustica/dsl/overrides.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "caustica/dsl/diagnostics.hpp"
#include "caustica/dsl/format.hpp"
#include "validate_util.hpp"

namespace caustica {

const std::vector<std::string>& overrideKeys() {
    static const std::vector<std::string> keys = {"width", "height", "slices", "filter", "light_scale", "max_gain", "gather", "deposits"};
    return keys;
}

namespace detail {

std::vector<ParamSpec> renderSpecs() {
    std::vector<ParamSpec> s;
    for (auto& k : overrideKeys()) s.push_back({k.c_str(), 1});
    return s;
}

std::string applyRenderValue(RenderSettings& r, const std::string& key, double value, const std::string& spelling) {
    auto whole = [&](int& field, int max) -> std::string {
        if (!(value >= 1.0 && value <= max && value == std::floor(value)))
            return fmt::format("'{}' must be a whole number from 1 to {}, got {}", key, max, spelling);
        field = static_cast<int>(value);
        return {};
    };
    auto real = [&](double& field, double lo, bool loOpen, double hi) -> std::string {
        bool good = (loOpen ? value > lo : value >= lo) && value <= hi;
        if (!good)
            return fmt::format("'{}' must be in {}{}, {}], got {}", key, loOpen ? '(' : '[', formatNumber(lo),
                               formatNumber(hi), spelling);
        field = value;
        return {};
    };
    if (key == "width") return whole(r.width, kMaxImageSize);
    if (key == "height") return whole(r.height, kMaxImageSize);
    if (key == "slices") return whole(r.slices, kMaxSlices);
    if (key == "filter") return real(r.filter, 0.0, false, kMaxFilter);
    if (key == "light_scale") return real(r.lightScale, 0.0, true, kMaxLightScale);
    if (key == "max_gain") return real(r.maxGain, 0.0, true, kMaxGain);
    if (key == "gather") {
        if (value != 0.0 && value != 1.0) return fmt::format("'gather' must be 0 or 1, got {}", spelling);
        r.gather = value == 1.0;
        return {};
    }
    if (key == "deposits") {
        if (value != 0.0 && value != 1.0) return fmt::format("'deposits' must be 0 or 1, got {}", spelling);
        r.deposits = value == 1.0;
        return {};
    }
    return fmt::format("unknown render parameter '{}'", key);
}

}  // namespace detail

void applyOverride(Scene& scene, const std::string& key, const std::string& value) {
    const auto& keys = overrideKeys();
    if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
        std::string known;
        for (auto& k : keys) known += (known.empty() ? "" : ", ") + k;
        throw std::invalid_argument(fmt::format("--set {}: unknown key '{}'{} (known keys: {})", key, key,
                                                didYouMean(key, keys), known));
    }
    double number = 0.0;
    const char* first = value.data();
    const char* last = value.data() + value.size();
    if (first != last && *first == '+') ++first;
    auto result = std::from_chars(first, last, number);
    if (value.empty() || result.ec != std::errc() || result.ptr != last || !std::isfinite(number))
        throw std::invalid_argument(fmt::format("--set {}={}: '{}' is not a number", key, value, value));
    RenderSettings r = scene.render;
    std::string problem = detail::applyRenderValue(r, key, number, value);
    if (!problem.empty()) throw std::invalid_argument(fmt::format("--set {}={}: {}", key, value, problem));
    scene.render = r;
}

void applyOverride(Scene& scene, const std::string& assignment) {
    auto eq = assignment.find('=');
    if (eq == std::string::npos)
        throw std::invalid_argument(fmt::format("--set '{}': expected key=value", assignment));
    applyOverride(scene, assignment.substr(0, eq), assignment.substr(eq + 1));
}

void applyOptionOverride(Scene& scene, const std::string& option, const std::string& key, int value) {
    const std::string spelling = std::to_string(value);
    RenderSettings r = scene.render;
    std::string problem = detail::applyRenderValue(r, key, double(value), spelling);
    if (!problem.empty()) throw std::invalid_argument(fmt::format("{} {}: {}", option, spelling, problem));
    scene.render = r;
}

}  // namespace caustica
