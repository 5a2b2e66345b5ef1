// Names of the cases of parametrized tests (the name generators of INSTANTIATE_TEST_SUITE_P),
// which GoogleTest takes only of letters, digits and '_'.
//
// A parametrized test's full name is Prefix/Fixture.Test/Case: here the prefix is the suite the
// test belongs to, the test keeps the name it is known by, and the fixture says what the cases
// vary (SweepPhysics/LightAngle.LambertianFloorRadiance/At30Degrees). GoogleTest keys the
// parametrized fixtures by name across the whole binary, so each needs a name of its own, even in
// an anonymous namespace.
#pragma once

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

namespace caustica::test {

// `text` with every character other than a letter or digit as '_': "fig4-ellipsoid" -> "fig4_ellipsoid".
inline std::string caseName(std::string_view text) {
    std::string name;
    for (char c : text) name += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
    return name;
}

// A number as the shortest text that reads back as it, for a name: 0.25 -> "0_25", 1e-06 -> "1e_06".
inline std::string numberName(double value) { return caseName(fmt::format("{}", value)); }

// A scene file's name without its directory and extension: ".../fig4-ellipsoid.scene" -> "fig4_ellipsoid".
inline std::string fileCaseName(const std::string& path) { return caseName(std::filesystem::path(path).stem().string()); }

// The .scene files in `directory`, sorted: the cases of a test that each scene there must pass.
// Empty where the directory cannot be read (a test that counts them then fails).
inline std::vector<std::string> sceneFiles(const std::string& directory) {
    std::vector<std::string> paths;
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(directory, ec))
        if (entry.path().extension() == ".scene") paths.push_back(entry.path().string());
    std::sort(paths.begin(), paths.end());
    return paths;
}

// The name generator for cases that are scene files: the file's name.
inline std::string sceneFileName(const ::testing::TestParamInfo<std::string>& info) { return fileCaseName(info.param); }

// The name generator for cases that carry their own name (a `name` member).
struct NamedCase {
    template <class T>
    std::string operator()(const ::testing::TestParamInfo<T>& info) const {
        return caseName(info.param.name);
    }
};

}  // namespace caustica::test
