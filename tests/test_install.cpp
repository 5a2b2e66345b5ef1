// The installed package: this build installed with `cmake --install` into a scratch prefix, then
// examples/embed, a separate CMake project, configured against it (find_package(Caustica) through
// CMAKE_PREFIX_PATH alone), built and run on a small scene. Fails when an install rule, the
// package's config or the exported targets break, or when the installed engine cannot render.
// And the libraries configured alone, without what only the program, the viewer and the tests need.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <caustica/image.hpp>

#include "cli_test.hpp"

namespace {

namespace fs = std::filesystem;
using caustica::test::RunResult;
using caustica::test::runCommand;

std::string quoted(const fs::path& path) { return "'" + path.string() + "'"; }

std::string readText(const fs::path& path) {
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
}

double meanRadiance(const caustica::ImageRGBA& image) {
    double sum = 0.0;
    for (std::size_t i = 0; i < image.pixels.size(); i += 4)
        sum += image.pixels[i] + image.pixels[i + 1] + image.pixels[i + 2];
    return sum / (3.0 * double(image.width) * double(image.height));
}

// One line the example prints per image: "<file>: WxH, N planes, mean radiance M".
struct PrintedImage {
    std::string file;
    int width = 0, height = 0;
    double mean = 0.0;
};

std::vector<PrintedImage> printedImages(const std::string& output) {
    static const std::regex line(R"((\S+\.exr): (\d+)x(\d+), \d+ planes, mean radiance ([0-9.eE+-]+))");
    std::vector<PrintedImage> images;
    for (std::sregex_iterator it(output.begin(), output.end(), line), end; it != end; ++it)
        images.push_back({(*it)[1], std::stoi((*it)[2]), std::stoi((*it)[3]), std::stod((*it)[4])});
    return images;
}

TEST(Install, EmbedExampleBuildsAgainstTheInstalledPackageAndRenders) {
    // Inside the build tree, so that a compiler cache sees the same paths on every run.
    const fs::path work = fs::path(CAUSTICA_BUILD_DIR) / "install-test";
    const fs::path prefix = work / "prefix", build = work / "embed-build", out = work / "out";
    fs::remove_all(work);
    const std::string cmake = quoted(CAUSTICA_CMAKE_COMMAND);

    const RunResult install = runCommand(cmake + " --install " + quoted(CAUSTICA_BUILD_DIR) + " --config " +
                                         CAUSTICA_BUILD_CONFIG + " --prefix " + quoted(prefix));
    ASSERT_EQ(install.exitCode, 0) << install.output;
    const fs::path packageDir = prefix / CAUSTICA_INSTALL_LIBDIR / "cmake" / "Caustica";
    for (const fs::path& file :
         {prefix / "include/caustica/renderer.hpp", prefix / "include/caustica/dsl/scene.hpp",
          prefix / "include/caustica/glsl/caustica_shared.h", prefix / CAUSTICA_INSTALL_LIBDIR / "libcaustica_engine.a",
          prefix / CAUSTICA_INSTALL_LIBDIR / "libcaustica_dsl.a", packageDir / "CausticaConfig.cmake",
          packageDir / "CausticaConfigVersion.cmake", packageDir / "CausticaTargets.cmake", prefix / "bin/caustica"})
        EXPECT_TRUE(fs::is_regular_file(file)) << file << " was not installed";
    // The package is relocatable: nothing in it points back into the source or the build tree.
    for (const fs::directory_entry& entry : fs::directory_iterator(packageDir)) {
        const std::string text = readText(entry.path());
        EXPECT_EQ(text.find(CAUSTICA_SOURCE_DIR), std::string::npos) << entry.path() << " names the source tree";
        EXPECT_EQ(text.find(CAUSTICA_BUILD_DIR), std::string::npos) << entry.path() << " names the build tree";
    }

    std::string configure = cmake + " -S " + quoted(fs::path(CAUSTICA_SOURCE_DIR) / "examples/embed") + " -B " +
                            quoted(build) + " -G '" + CAUSTICA_CMAKE_GENERATOR + "' -DCMAKE_BUILD_TYPE=" +
                            CAUSTICA_BUILD_CONFIG + " -DCMAKE_PREFIX_PATH=" + quoted(prefix) +
                            " -DCMAKE_CXX_COMPILER=" + quoted(CAUSTICA_CXX_COMPILER) +
                            " -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF";
    if (std::string(CAUSTICA_CXX_LAUNCHER).size() > 0)
        configure += " -DCMAKE_CXX_COMPILER_LAUNCHER=" + quoted(CAUSTICA_CXX_LAUNCHER);
    const RunResult configured = runCommand(configure);
    ASSERT_EQ(configured.exitCode, 0) << configured.output;
    EXPECT_NE(readText(build / "CMakeCache.txt").find("Caustica_DIR:PATH=" + packageDir.string()), std::string::npos)
        << "find_package(Caustica) did not take the package just installed";
    const RunResult built = runCommand(cmake + " --build " + quoted(build));
    ASSERT_EQ(built.exitCode, 0) << built.output;

    const RunResult ran = runCommand(quoted(build / "caustica_embed") + " " +
                                     quoted(fs::path(CAUSTICA_SOURCE_DIR) / "samples/fig4-ellipsoid.scene") + " " +
                                     quoted(out) + " width=32 height=24 slices=16");
    ASSERT_EQ(ran.exitCode, 0) << ran.output;
    const std::vector<PrintedImage> images = printedImages(ran.output);
    ASSERT_EQ(images.size(), 2u) << ran.output;
    EXPECT_EQ(images[0].file, (out / "fig4-ellipsoid.exr").string());  // the scene file
    EXPECT_EQ(images[1].file, (out / "glass-sphere.exr").string());    // the scene built in code
    for (const PrintedImage& printed : images) {
        EXPECT_EQ(printed.width, 32) << printed.file;
        EXPECT_EQ(printed.height, 24) << printed.file;
        EXPECT_GT(printed.mean, 1e-3) << printed.file << " is black";
        const caustica::ImageRGBA image = caustica::readImage(printed.file);
        EXPECT_EQ(image.width, 32) << printed.file;
        EXPECT_EQ(image.height, 24) << printed.file;
        EXPECT_NEAR(meanRadiance(image), printed.mean, 1e-5 + 1e-4 * printed.mean) << printed.file;
    }
    if (!HasFailure()) fs::remove_all(work);
}

// CAUSTICA_BUILD_CLI=OFF configures the libraries alone, their package's install rules without the
// program. CLI11, nlohmann-json and GoogleTest are made unfindable (a find_package of one fails
// the configure); GLFW and Dear ImGui would be looked for through pkg-config, whose results the
// cache keeps.
TEST(Install, LibrariesAloneConfigureWithoutTheProgramsDependencies) {
    const fs::path build = fs::path(CAUSTICA_BUILD_DIR) / "install-test-libraries";
    fs::remove_all(build);
    const RunResult configured =
        runCommand(quoted(CAUSTICA_CMAKE_COMMAND) + " -S " + quoted(CAUSTICA_SOURCE_DIR) + " -B " + quoted(build) +
                   " -G '" + CAUSTICA_CMAKE_GENERATOR + "' -DCMAKE_CXX_COMPILER=" + quoted(CAUSTICA_CXX_COMPILER) +
                   " -DCAUSTICA_BUILD_CLI=OFF -DCMAKE_DISABLE_FIND_PACKAGE_CLI11=ON"
                   " -DCMAKE_DISABLE_FIND_PACKAGE_nlohmann_json=ON -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON");
    ASSERT_EQ(configured.exitCode, 0) << configured.output;
    const std::string cache = readText(build / "CMakeCache.txt");
    EXPECT_EQ(cache.find("GLFW3"), std::string::npos) << "GLFW was looked for";
    EXPECT_EQ(cache.find("IMGUI"), std::string::npos) << "Dear ImGui was looked for";
    const std::string install = readText(build / "cmake_install.cmake");
    EXPECT_NE(install.find("libcaustica_engine.a"), std::string::npos) << install;
    EXPECT_NE(install.find("CausticaConfig.cmake"), std::string::npos) << install;
    EXPECT_EQ(install.find("/bin/caustica"), std::string::npos) << "the program is installed without being built";
    if (!HasFailure()) fs::remove_all(build);
}

}  // namespace
