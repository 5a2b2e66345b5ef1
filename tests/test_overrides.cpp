// `--set PATH=VALUE`: overrides of any scene value, applied to the syntax tree before validation
// (caustica/dsl/overrides.hpp), and the commands that take them.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <caustica/dsl/format.hpp>
#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/image.hpp>

#include "cli_test.hpp"

namespace caustica::test {
namespace {

namespace fs = std::filesystem;

// Two lights, a perturbed shape and a tree, no environment and no bounds.
const char* kBase = R"(render { width 64 height 48 slices 32 }
camera { eye 0 1 3  target 0 0.3 0  fov 40 }
light { direction 0 -1 -0.5  irradiance 3 3 3 }
light { direction 0.2 -1 -0.4  irradiance 1 1 1 }
material glass { ior 1.5  roughness 0.05 }
material floor { albedo 0.8 0.8 0.8 }
object lens {
  material glass
  ellipsoid { center 0 0.5 0  radii 0.6 0.4 0.4
    perturb 0.4 sphere { center 0.3 0.6 0  radius 0.2 } }
  rotate 0 1 0 20
}
object cup {
  material glass
  subtract { cylinder { center 0 0 0  axis 0 1 0  radius 0.3 }  sphere { center 0 0.4 0  radius 0.25 } }
}
object floor { material floor  plane { point 0 0 0  normal 0 1 0 } }
)";

struct Applied {
    LoadResult result;
    SyntaxTree tree;
    std::vector<std::string> errors;  // Diagnostic::str() of each error
};

Applied apply(const std::vector<std::string>& sets, const std::string& text = kBase) {
    std::vector<Override> overrides;
    for (const auto& s : sets) overrides.push_back(setArgument(s));
    Applied a;
    a.result = parseSceneText(text, "base.scene", overrides, &a.tree);
    for (const auto& d : a.result.diagnostics)
        if (d.isError()) a.errors.push_back(d.str());
    return a;
}

// The base scene with `from` replaced by `to`, in canonical form.
std::string edited(const std::string& from, const std::string& to) {
    std::string text = kBase;
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    return formatSceneText(text, "base.scene");
}

// Applying `set` gives the same canonical scene as editing the file by hand.
void expectSameAsEdit(const std::string& set, const std::string& from, const std::string& to) {
    Applied a = apply({set});
    ASSERT_TRUE(a.result.ok()) << set << ": " << (a.errors.empty() ? "" : a.errors[0]);
    EXPECT_EQ(formatSyntax(a.tree), edited(from, to)) << set;
}

std::string firstError(const std::vector<std::string>& sets) {
    Applied a = apply(sets);
    EXPECT_FALSE(a.result.ok());
    return a.errors.empty() ? std::string() : a.errors.front();
}

TEST(SceneOverrides, RenderKeysBareAndInTheirBlock) {
    Applied a = apply({"slices=64", "render.filter=2", "render.gather=1"});
    ASSERT_TRUE(a.result.ok()) << a.errors[0];
    EXPECT_EQ(a.result.scene->render.slices, 64);
    EXPECT_EQ(a.result.scene->render.filter, 2.0);
    EXPECT_TRUE(a.result.scene->render.gather);
    expectSameAsEdit("width=100", "width 64", "width 100");
    expectSameAsEdit("render.light_scale=0.5", "slices 32", "slices 32 light_scale 0.5");
}

TEST(SceneOverrides, CameraVectorsWithCommasOrSpaces) {
    expectSameAsEdit("camera.fov=30", "fov 40", "fov 30");
    expectSameAsEdit("camera.eye=0,2,3", "eye 0 1 3", "eye 0 2 3");
    expectSameAsEdit("camera.eye=0 2 3", "eye 0 1 3", "eye 0 2 3");
    expectSameAsEdit("camera.up=0,1,0.1", "fov 40", "fov 40 up 0 1 0.1");
    Applied a = apply({"camera.target=0,0.5,0"});
    ASSERT_TRUE(a.result.ok());
    EXPECT_EQ(a.result.scene->camera.target, glm::dvec3(0.0, 0.5, 0.0));
}

TEST(SceneOverrides, LightsByIndex) {
    expectSameAsEdit("light.1.irradiance=2,2,2", "irradiance 1 1 1", "irradiance 2 2 2");
    expectSameAsEdit("light.0.direction=0,-1,-0.2", "direction 0 -1 -0.5", "direction 0 -1 -0.2");
    expectSameAsEdit("light.1.frame=world", "irradiance 1 1 1", "irradiance 1 1 1 frame world");
    // With one light its index may be left out.
    const std::string one = "camera { eye 0 1 3 target 0 0 0 }\nlight { direction 0 -1 -1 irradiance 1 1 1 }\n";
    Applied a = apply({"light.irradiance=4,4,4"}, one);
    ASSERT_TRUE(a.result.ok()) << a.errors[0];
    EXPECT_EQ(a.result.scene->lights[0].irradiance, glm::dvec3(4.0));
}

TEST(SceneOverrides, EnvironmentAndBoundsAreAddedWhenMissing) {
    Applied a = apply({"environment.radiance=0.1,0.2,0.3", "bounds.min=-3,-0.1,-3"});
    ASSERT_TRUE(a.result.ok()) << a.errors[0];
    EXPECT_EQ(a.result.scene->environment, glm::dvec3(0.1, 0.2, 0.3));
    EXPECT_TRUE(a.result.scene->bounds.given);
    EXPECT_EQ(a.result.scene->bounds.min, glm::dvec3(-3.0, -0.1, -3.0));
    EXPECT_EQ(a.result.scene->bounds.max, glm::dvec3(2.0));  // the default box's
    Applied b = apply({"bounds.max=1,1,1"});
    ASSERT_TRUE(b.result.ok()) << b.errors[0];
    EXPECT_EQ(b.result.scene->bounds.min, glm::dvec3(-2.0));
    EXPECT_EQ(b.result.scene->bounds.max, glm::dvec3(1.0));
}

TEST(SceneOverrides, MaterialParameters) {
    expectSameAsEdit("material.glass.ior=1.33", "ior 1.5", "ior 1.33");
    expectSameAsEdit("material.glass.absorption=0.1,0.1,0", "ior 1.5", "ior 1.5 absorption 0.1 0.1 0");
    expectSameAsEdit("material.floor.schlick=0.2", "albedo 0.8 0.8 0.8", "albedo 0.8 0.8 0.8 schlick 0.2");
    expectSameAsEdit("material.glass.scattering=1,2,3", "ior 1.5", "ior 1.5 scattering 1 2 3");
    expectSameAsEdit("material.glass.phase=-0.4", "ior 1.5", "ior 1.5 phase -0.4");
    expectSameAsEdit("material.glass.emission=0.5,0,0", "ior 1.5", "ior 1.5 emission 0.5 0 0");
}

TEST(SceneOverrides, ObjectMaterialAndTransforms) {
    expectSameAsEdit("object.cup.material=floor", "material glass\n  subtract", "material floor\n  subtract");
    // The object's one rotate is replaced; a translate it does not have is added after it.
    expectSameAsEdit("object.lens.rotate=0,1,0,45", "rotate 0 1 0 20", "rotate 0 1 0 45");
    expectSameAsEdit("object.lens.translate=0,0.1,0", "rotate 0 1 0 20", "rotate 0 1 0 20 translate 0 0.1 0");
    expectSameAsEdit("object.floor.scale=2", "normal 0 1 0 } }", "normal 0 1 0 } scale 2 }");
}

TEST(SceneOverrides, ShapesDepthFirstAndPerturbations) {
    // One shape: the index may be left out.
    expectSameAsEdit("object.lens.shape.radii=0.5,0.4,0.4", "radii 0.6 0.4 0.4", "radii 0.5 0.4 0.4");
    expectSameAsEdit("object.lens.shape.0.center=0,0.6,0", "center 0 0.5 0", "center 0 0.6 0");
    // The parts of a tree, depth first: 0 the cylinder, 1 the sphere.
    expectSameAsEdit("object.cup.shape.1.radius=0.2", "radius 0.25", "radius 0.2");
    expectSameAsEdit("object.cup.shape.0.translate=0,0.1,0", "radius 0.3 }", "radius 0.3 translate 0 0.1 0 }");
    // A perturbation's form factor and its shape's parameters.
    expectSameAsEdit("object.lens.shape.perturb.0=-0.3", "perturb 0.4", "perturb -0.3");
    expectSameAsEdit("object.lens.shape.0.perturb.0.radius=0.25", "radius 0.2 }", "radius 0.25 }");
    Applied a = apply({"object.lens.shape.perturb.0=0.7"});
    ASSERT_TRUE(a.result.ok()) << a.errors[0];
    EXPECT_EQ(a.result.scene->objects[0].root.shape.perturbations[0].factor, 0.7);
}

TEST(SceneOverrides, LaterOverridesWin) {
    Applied a = apply({"camera.fov=30", "camera.fov=35"});
    ASSERT_TRUE(a.result.ok());
    EXPECT_EQ(a.result.scene->camera.fov, 35.0);
}

// The value goes through the scene language's own checks, reported at the argument.
TEST(SceneOverrides, ValuesAreCheckedLikeTheFileWithTheArgumentNamed) {
    EXPECT_EQ(firstError({"camera.fov=200"}), "--set camera.fov=200: error: 'fov' must be in (0, 180) degrees, got 200");
    EXPECT_EQ(firstError({"camera.eye=0,2"}), "--set camera.eye=0,2: error: 'eye' takes 3 numbers, got 2");
    EXPECT_EQ(firstError({"width=0"}), "--set width=0: error: 'width' must be a whole number from 1 to 8192, got 0");
    EXPECT_EQ(firstError({"material.glass.ior=abc"}),
              "--set material.glass.ior=abc: error: 'ior' takes numbers, got the name 'abc'");
    EXPECT_EQ(firstError({"material.floor.albedo=2,0,0"}),
              "--set material.floor.albedo=2,0,0: error: 'albedo' must be in [0, 1], got 2");
    EXPECT_EQ(firstError({"material.glass.phase=1"}), "--set material.glass.phase=1: error: 'phase' must be in (-1, 1), got 1");
    EXPECT_EQ(firstError({"material.glass.scattering=0,-1,0"}),
              "--set material.glass.scattering=0,-1,0: error: 'scattering' must not be negative, got -1");
    EXPECT_EQ(firstError({"material.floor.scattering=1,1,1"}),
              "--set material.floor.scattering=1,1,1: error: parameter 'scattering' is not used by an opaque receiver "
              "(one with 'albedo', 'schlick' or 'coat' and no 'ior'): a medium is transparent");
    // The override made the floor transparent: the file's own albedo is the error, where it is written.
    EXPECT_EQ(firstError({"material.floor.ior=1.2"}),
              "base.scene:6:18: error: parameter 'albedo' is not used by a transparent material (one with 'ior')");
    EXPECT_EQ(firstError({"object.lens.material=nosuch"}),
              "--set object.lens.material=nosuch: error: undefined material 'nosuch'");
    EXPECT_EQ(firstError({"light.0.direction=0,-1,1"})
                  .rfind("--set light.0.direction=0,-1,1: error: light travels towards the camera", 0),
              0u);
    EXPECT_EQ(firstError({"object.lens.shape.perturb.0=1,2"}),
              "--set object.lens.shape.perturb.0=1,2: error: 'perturb' takes 1 number (the form factor) before its "
              "shape, got 2");
}

TEST(SceneOverrides, UnknownPathsSayWhatIsValid) {
    EXPECT_EQ(firstError({"material.glas.ior=1.33"}),
              "--set material.glas.ior=1.33: error: no material 'glas'; did you mean 'glass'? (materials: glass, floor)");
    const std::string foc = firstError({"camera.foc=30"});
    EXPECT_NE(foc.find("did you mean 'fov'"), std::string::npos) << foc;
    EXPECT_NE(foc.find("camera.eye, camera.target, camera.up, camera.fov"), std::string::npos) << foc;
    const std::string key = firstError({"nosuch=1"});
    EXPECT_EQ(key.rfind("--set nosuch=1: error: unknown key 'nosuch'", 0), 0u) << key;
    EXPECT_NE(key.find("material.NAME.KEY"), std::string::npos) << key;
    EXPECT_NE(firstError({"light.2.irradiance=1,1,1"}).find("no light 2: the scene has 2 lights (light.0, light.1)"),
              std::string::npos);
    EXPECT_NE(firstError({"light.irradiance=1,1,1"})
                  .find("the scene has 2 lights: say which, light.0.irradiance or light.1.irradiance"),
              std::string::npos);
    const std::string shape = firstError({"object.cup.shape.radius=1"});
    EXPECT_NE(shape.find("object.cup.shape.0 (cylinder), object.cup.shape.1 (sphere)"), std::string::npos) << shape;
    const std::string param = firstError({"object.lens.shape.radius=1"});
    EXPECT_NE(param.find("object 'lens' shape 0 (ellipsoid) has no 'radius'; did you mean 'radii'?"), std::string::npos)
        << param;
    EXPECT_NE(param.find("object.lens.shape.perturb.K.KEY"), std::string::npos) << param;
    EXPECT_NE(firstError({"object.lens.shape.perturb.3=1"}).find("has 1 perturbation"), std::string::npos);
    EXPECT_NE(firstError({"object.lense.material=floor"}).find("did you mean 'lens'?"), std::string::npos);
    EXPECT_NE(firstError({"camera"}).find("expected PATH=VALUE"), std::string::npos);
    EXPECT_NE(firstError({"camera=1"}).find("'camera' needs a key: camera.eye"), std::string::npos);
    EXPECT_NE(firstError({"camera.fov.x=1"}).find("has nothing inside it"), std::string::npos);
    EXPECT_NE(firstError({"camera.fov="}).find("no value after '='"), std::string::npos);
    EXPECT_NE(firstError({"camera.fov=1.5x"}).find("bad value '1.5x': malformed number"), std::string::npos);
    EXPECT_NE(firstError({"camera.fov={}"}).find("bad value '{}'"), std::string::npos);
    EXPECT_NE(firstError({"camera..fov=1"}).find("is not a path"), std::string::npos);
}

TEST(SceneOverrides, ATransformThatRepeatsIsRefused) {
    const std::string text = std::string(kBase) + "object twice { material glass  sphere { center 0 0 0 radius 0.1 }"
                                                  "  translate 1 0 0  translate 0 1 0 }\n";
    Applied a = apply({"object.twice.translate=0,0,0"}, text);
    ASSERT_FALSE(a.errors.empty());
    EXPECT_NE(a.errors[0].find("object 'twice' has 2 'translate' transforms"), std::string::npos) << a.errors[0];
}

// Every bad override is reported, each at its own argument; the file's own errors come first.
TEST(SceneOverrides, EveryErrorIsReported) {
    Applied a = apply({"camera.fov=200", "material.glas.ior=1", "slices=0"});
    ASSERT_EQ(a.errors.size(), 3u);
    std::string all;
    for (auto& e : a.errors) all += e + "\n";
    for (const char* arg : {"--set camera.fov=200:", "--set material.glas.ior=1:", "--set slices=0:"})
        EXPECT_NE(all.find(arg), std::string::npos) << all;
    Applied b = apply({"camera.fov=200"}, std::string(kBase) + "object x { }\n");
    ASSERT_GE(b.errors.size(), 2u);
    EXPECT_EQ(b.errors[0].rfind("base.scene:", 0), 0u) << b.errors[0];
}

// Whatever is typed after --set gives diagnostics, never an exception or a crash.
TEST(SceneOverrides, OddArgumentsGiveErrorsNotCrashes) {
    for (const char* arg : {"", "=", ".", "=1", "..=1", "camera.=1", ".fov=1", "light.999999999999.direction=0,0,1",
                            "object.lens.shape.99999999=1", "object.lens.shape.0.perturb.=1", "object.lens.shape.0.perturb=1",
                            "object.lens.shape.0.perturb.0.perturb.0=1", "object.floor.shape.perturb.0=1",
                            "material.glass.ior=1,2,3,4,5,6,7,8,9", "camera.eye=,,,", "camera.eye=1e999,0,0",
                            "camera.eye=1e31,0,0", "material.glass=1", "object.lens=1", "light=1", "light.0=1",
                            "render.width.x=1", "object.cup.shape.1.perturb.0=1", "camera.fov=\xc3\xa9"}) {
        Applied a;
        ASSERT_NO_THROW(a = apply({arg})) << arg;
        EXPECT_FALSE(a.result.ok()) << arg;
        ASSERT_FALSE(a.errors.empty()) << arg;
        EXPECT_NE(a.errors.back().find(std::string("--set ") + arg + ": error: "), std::string::npos)
            << arg << " -> " << a.errors.back();
    }
}

// ---- the commands that take --set -----------------------------------------------------------------

std::string sample() { return std::string("'") + CAUSTICA_SOURCE_DIR + "/samples/fig4-ellipsoid.scene'"; }

fs::path scratch(const std::string& name) {
    fs::path dir = fs::temp_directory_path() / ("caustica-overrides-" + name + "-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

double meanAbsDifference(const ImageRGBA& a, const ImageRGBA& b) {
    if (a.pixels.size() != b.pixels.size() || a.pixels.empty()) return 1e30;
    double sum = 0.0;
    for (std::size_t i = 0; i < a.pixels.size(); ++i) sum += std::abs(double(a.pixels[i]) - double(b.pixels[i]));
    return sum / double(a.pixels.size());
}

TEST(CliOverrides, RenderAppliesScenePaths) {
    const fs::path dir = scratch("render");
    const std::string plain = (dir / "plain.exr").string(), lit = (dir / "lit.exr").string();
    const std::string size = " --width 32 --height 24 --slices 8 -q -o ";
    RunResult a = runCaustica("render " + sample() + size + "'" + plain + "'");
    ASSERT_EQ(a.exitCode, 0) << a.output;
    RunResult b = runCaustica("render " + sample() + size + "'" + lit + "' --set light.0.irradiance=9,9,9 --set render.filter=0");
    ASSERT_EQ(b.exitCode, 0) << b.output;
    EXPECT_GT(meanAbsDifference(readImage(plain), readImage(lit)), 0.01);
    RunResult bad = runCaustica("render " + sample() + size + "'" + lit + "' --set camera.fov=200");
    EXPECT_EQ(bad.exitCode, 2) << bad.output;
    EXPECT_NE(bad.output.find("--set camera.fov=200: error: 'fov' must be in (0, 180) degrees, got 200"), std::string::npos)
        << bad.output;
    RunResult width = runCaustica("render " + sample() + " --width 0 -q -o '" + lit + "'");
    EXPECT_EQ(width.exitCode, 2) << width.output;
    EXPECT_NE(width.output.find("--width 0: error: 'width' must be a whole number"), std::string::npos) << width.output;
    fs::remove_all(dir);
}

TEST(CliOverrides, ReferenceAppliesScenePaths) {
    const fs::path dir = scratch("reference");
    const std::string out = (dir / "ref.exr").string();
    RunResult a = runCaustica("reference " + sample() + " --spp 1 -q -o '" + out + "' --set width=20 --set height=10 "
                              "--set material.glass.ior=1.33");
    ASSERT_EQ(a.exitCode, 0) << a.output;
    const ImageRGBA image = readImage(out);
    EXPECT_EQ(image.width, 20);
    EXPECT_EQ(image.height, 10);
    RunResult bad = runCaustica("reference " + sample() + " --spp 1 -q -o '" + out + "' --set material.glas.ior=1.33");
    EXPECT_EQ(bad.exitCode, 2) << bad.output;
    EXPECT_NE(bad.output.find("--set material.glas.ior=1.33: error: no material 'glas'; did you mean 'glass'?"),
              std::string::npos)
        << bad.output;
    fs::remove_all(dir);
}

TEST(CliOverrides, BenchAppliesScenePaths) {
    RunResult a = runCaustica("bench " + sample() + " --sizes 24x16 --runs 1 --warmup 0 --set slices=6 --set camera.fov=30");
    ASSERT_EQ(a.exitCode, 0) << a.output;
    EXPECT_NE(a.output.find("24x16 6 slices"), std::string::npos) << a.output;
    RunResult bad = runCaustica("bench " + sample() + " --sizes 24x16 --runs 1 --warmup 0 --set camera.fov=0");
    EXPECT_EQ(bad.exitCode, 2) << bad.output;
    EXPECT_NE(bad.output.find("--set camera.fov=0: error: 'fov' must be in (0, 180)"), std::string::npos) << bad.output;
}

// Among several scenes, bench says which one a --set does not fit.
TEST(CliOverrides, BenchNamesTheSceneAnOverrideDoesNotFit) {
    const fs::path dir = scratch("bench-scenes");
    const fs::path other = dir / "no-glass.scene";
    std::ofstream(other) << "light { direction 0 -1 -1 irradiance 1 1 1 }\n"
                            "material stone { albedo 0.5 0.5 0.5 }\n"
                            "object o { material stone sphere { center 0 0 0 radius 1 } }\n";
    RunResult r = runCaustica("bench " + sample() + " '" + other.string() +
                              "' --sizes 16x12 --runs 1 --warmup 0 --set material.glass.ior=1.4");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("--set material.glass.ior=1.4: error: no material 'glass'"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("caustica bench: error: " + other.string() + " cannot be loaded with these options"),
              std::string::npos)
        << r.output;
    EXPECT_EQ(r.output.find("fig4-ellipsoid.scene cannot be loaded"), std::string::npos) << r.output;
    fs::remove_all(dir);
}

// The viewer checks its scene before it opens a window; the window's run is in test_viewer.cpp.
TEST(CliOverrides, ViewRefusesABadOverrideBeforeItsWindow) {
#ifndef CAUSTICA_HAS_VIEWER
    GTEST_SKIP() << "built without the viewer (CAUSTICA_BUILD_VIEWER=OFF)";
#endif
    RunResult bad = runCaustica("view " + sample() + " --frames 1 --set object.lens.shape.radii=0.5,0,0.5");
    EXPECT_EQ(bad.exitCode, 2) << bad.output;
    EXPECT_NE(bad.output.find("--set object.lens.shape.radii=0.5,0,0.5: error: 'radii' must be positive, got 0"),
              std::string::npos)
        << bad.output;
}

// The viewer renders at its window's size: it says so for a --set of the scene's size (here
// before it refuses the window's size, so without a window).
TEST(CliOverrides, ViewWarnsThatItsWindowSetsTheSize) {
#ifndef CAUSTICA_HAS_VIEWER
    GTEST_SKIP() << "built without the viewer (CAUSTICA_BUILD_VIEWER=OFF)";
#endif
    RunResult r = runCaustica("view " + sample() + " --frames 1 --set width=64 --set render.height=48 --width 8 --height 600");
    EXPECT_EQ(r.exitCode, 2) << r.output;
    EXPECT_NE(r.output.find("warning: --set width=64: the viewer renders at its window's size"), std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find("warning: --set render.height=48: the viewer renders at its window's size"), std::string::npos)
        << r.output;
}

TEST(CliOverrides, HelpNamesScenePaths) {
    std::vector<std::string> commands = {"render", "reference", "bench"};
#ifdef CAUSTICA_HAS_VIEWER
    commands.push_back("view");
#endif
    for (const std::string& command : commands) {
        RunResult help = runCaustica(command + " --help");
        EXPECT_EQ(help.exitCode, 0) << help.output;
        EXPECT_NE(help.output.find("PATH=VALUE"), std::string::npos) << command << ":\n" << help.output;
    }
}

}  // namespace
}  // namespace caustica::test
