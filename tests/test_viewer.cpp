// `caustica view`: the window under Xvfb (lavapipe), and the edit path the panel uses, driven in
// process through ViewSession without a window.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <caustica/dsl/format.hpp>
#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/image.hpp>

#include "view_session.hpp"
#include "vk_test.hpp"

namespace caustica::test {
namespace {

namespace fs = std::filesystem;
using namespace caustica::view;

std::string samplePath(const char* name) { return std::string(CAUSTICA_SOURCE_DIR) + "/samples/" + name; }

fs::path scratchDir(const std::string& name) {
    fs::path dir = fs::temp_directory_path() / ("caustica-viewer-" + name + "-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

int run(const std::string& command, std::string& output) {
    output.clear();
    FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
    if (!pipe) return -1;
    char buffer[4096];
    while (std::fgets(buffer, sizeof buffer, pipe)) output += buffer;
    const int status = ::pclose(pipe);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Mean of channel `c` (0..2; 3: mean of RGB) over the box [x0, x1) x [y0, y1) in fractions of the image.
double mean(const ImageRGBA& image, double x0, double y0, double x1, double y1, int c = 3) {
    double sum = 0.0;
    int n = 0;
    for (int y = int(y0 * image.height); y < int(y1 * image.height); ++y)
        for (int x = int(x0 * image.width); x < int(x1 * image.width); ++x) {
            const float* p = image.at(x, y);
            sum += c == 3 ? (p[0] + p[1] + p[2]) / 3.0 : p[c];
            ++n;
        }
    return n ? sum / n : 0.0;
}

double meanAbsDifference(const ImageRGBA& a, const ImageRGBA& b) {
    if (a.pixels.size() != b.pixels.size() || a.pixels.empty()) return 1e30;
    double sum = 0.0;
    for (std::size_t i = 0; i < a.pixels.size(); ++i)
        if (i % 4 != 3) sum += std::abs(double(a.pixels[i]) - double(b.pixels[i]));
    return sum / double(a.pixels.size() / 4 * 3);
}

TEST(ViewerWindow, HeadlessFramesWriteScreenshots) {
#ifndef CAUSTICA_HAS_VIEWER
    GTEST_SKIP() << "built without the viewer (CAUSTICA_BUILD_VIEWER=OFF)";
#else
    std::string out;
    if (run("command -v xvfb-run", out) != 0) GTEST_SKIP() << "xvfb-run is not installed";
    const fs::path dir = scratchDir("window");
    const std::string shot = (dir / "render.png").string(), window = (dir / "window.png").string();
    const std::string command = fmt::format(
        "xvfb-run -a -s '-screen 0 320x240x24' '{}' view '{}' --width 96 --height 72 --scale 1 --slices 12 "
        "--no-refine --frames 2 --screenshot '{}' --window-screenshot '{}' --validate",
        CAUSTICA_BINARY, samplePath("fig4-ellipsoid.scene"), shot, window);
    const int code = run(command, out);
    ASSERT_EQ(code, 0) << command << "\n" << out;
    EXPECT_NE(out.find("frames: 2"), std::string::npos) << out;

    const ImageRGBA render = readImage(shot);
    // The panel is a column beside the image, not over it: the render is the rest of the window.
    EXPECT_EQ(render.height, 72);
    EXPECT_GT(render.width, 0);
    EXPECT_LT(render.width, 96);
    EXPECT_NE(out.find(fmt::format("panel {} px wide beside the image", 96 - render.width)), std::string::npos) << out;
    // A lit floor and the dark environment: the picture is not one colour.
    double lo = 1e9, hi = -1e9;
    for (std::size_t i = 0; i < render.pixels.size(); i += 4) {
        lo = std::min<double>(lo, render.pixels[i + 1]);
        hi = std::max<double>(hi, render.pixels[i + 1]);
    }
    EXPECT_GT(hi - lo, 0.1);

    // The window, panel included, at the window's size.
    const ImageRGBA shown = readImage(window);
    EXPECT_EQ(shown.width, 96);
    EXPECT_EQ(shown.height, 72);
    // The window's columns right of the panel show the render unscaled (--scale 1), each pixel
    // within the 8-bit encodings' rounding.
    if (shown.width == 96 && render.height == 72) {
        const int left = 96 - render.width;
        double worst = 0.0;
        for (int y = 0; y < 72; ++y)
            for (int x = 0; x < render.width; ++x)
                for (int c = 0; c < 3; ++c)
                    worst = std::max(worst, std::abs(double(shown.at(x + left, y)[c]) - double(render.at(x, y)[c])));
        EXPECT_LT(worst, 0.03);
    }

    // A screenshot without --frames takes one frame; --set reaches the viewer's scene.
    const std::string single = (dir / "single.png").string();
    const std::string once = fmt::format(
        "xvfb-run -a -s '-screen 0 320x240x24' '{}' view '{}' --width 96 --height 72 --no-refine --set slices=10 "
        "--screenshot '{}'",
        CAUSTICA_BINARY, samplePath("fig4-ellipsoid.scene"), single);
    ASSERT_EQ(run(once, out), 0) << once << "\n" << out;
    EXPECT_NE(out.find("frames: 1,"), std::string::npos) << out;
    EXPECT_NE(out.find(", 10 slices"), std::string::npos) << out;
    EXPECT_TRUE(fs::exists(single));
    fs::remove_all(dir);
#endif
}

TEST(ViewerWindow, HelpListsTheKeys) {
#ifndef CAUSTICA_HAS_VIEWER
    GTEST_SKIP() << "built without the viewer (CAUSTICA_BUILD_VIEWER=OFF)";
#else
    std::string out;
    ASSERT_EQ(run(fmt::format("'{}' view --help", CAUSTICA_BINARY), out), 0) << out;
    for (const char* key : {"screenshot", "reset the camera", "panel", "quit", "--frames", "--screenshot", "Ctrl+S",
                            "without --frames, after one frame"})
        EXPECT_NE(out.find(key), std::string::npos) << key << " missing from:\n" << out;
#endif
}

// A session as the window runs it, at a tiny size and without refinement.
class ViewSessionTest : public VulkanTest {
protected:
    ViewSession makeSession(const std::string& path, int slices = 24) {
        Scene scene = loadScene(path);
        scene.render.slices = slices;
        ViewState state(scene);
        ViewSettings vs = state.settings();
        vs.refine = false;
        vs.resolutionScale = 1.0;
        state.apply(SetViewSettings{vs});
        ViewSession session(context(), std::move(state), path);
        session.setViewport(64, 48);
        return session;
    }
    static ImageRGBA render(ViewSession& session) {
        session.forceNextFrame();
        EXPECT_TRUE(session.frame());
        EXPECT_TRUE(session.renderError().empty()) << session.renderError();
        return session.image();
    }
};

TEST_F(ViewSessionTest, AbsorptionDarkensWhatIsSeenThroughTheGlass) {
    ViewSession session = makeSession(samplePath("fig4-ellipsoid.scene"));
    const ImageRGBA clear = render(session);
    ASSERT_EQ(clear.width, 64);
    ASSERT_EQ(clear.height, 48);

    const Scene& scene = session.state().scene();
    int glass = -1;
    for (std::size_t i = 0; i < scene.materials.size(); ++i)
        if (scene.materials[i].transparent) glass = int(i);
    ASSERT_GE(glass, 0);
    Material m = scene.materials[std::size_t(glass)];
    m.absorption = glm::dvec3(8.0, 8.0, 8.0);  // per metre: the 0.8 m lens keeps a few per cent
    session.apply(SetMaterial{glass, m});
    EXPECT_TRUE(session.frame());  // the edit alone makes the next frame render
    const ImageRGBA dark = session.image();

    // The lens covers the middle of the picture; the floor's corners are outside it.
    const double insideBefore = mean(clear, 0.4, 0.35, 0.6, 0.55), insideAfter = mean(dark, 0.4, 0.35, 0.6, 0.55);
    EXPECT_LT(insideAfter, 0.6 * insideBefore) << insideBefore << " -> " << insideAfter;
    const double cornerBefore = mean(clear, 0.0, 0.9, 0.1, 1.0), cornerAfter = mean(dark, 0.0, 0.9, 0.1, 1.0);
    EXPECT_NEAR(cornerAfter, cornerBefore, 0.05 * cornerBefore + 1e-4);

    // An invalid value is refused and changes nothing.
    m.ior = -1.0;
    const auto revision = session.state().revision();
    EXPECT_THROW(session.apply(SetMaterial{glass, m}), std::invalid_argument);
    EXPECT_EQ(session.state().revision(), revision);
    EXPECT_FALSE(session.frame());  // nothing changed, refinement off: no render
}

TEST_F(ViewSessionTest, IrradianceScalesTheFloor) {
    ViewSession session = makeSession(samplePath("fig4-ellipsoid.scene"));
    const Light light = session.state().scene().lights.at(0);
    const ImageRGBA base = render(session);
    session.apply(SetLight{0, light.direction, light.irradiance * 2.0, light.frame});
    const ImageRGBA twice = render(session);
    session.apply(SetLight{0, light.direction, glm::dvec3(0.0), light.frame});
    const ImageRGBA unlit = render(session);
    // The floor near the bottom corners: what the light adds (over the environment's share, which
    // does not depend on it) doubles with the irradiance.
    const double ambient = mean(unlit, 0.0, 0.85, 0.15, 1.0);
    const double lit = mean(base, 0.0, 0.85, 0.15, 1.0) - ambient, lit2 = mean(twice, 0.0, 0.85, 0.15, 1.0) - ambient;
    ASSERT_GT(lit, 0.01);
    EXPECT_NEAR(lit2 / lit, 2.0, 0.05) << ambient << " + " << lit << " -> " << ambient << " + " << lit2;

    // Switching the light to the camera's frame keeps its direction: the picture stays.
    const LightFrame other = light.frame == LightFrame::World ? LightFrame::Camera : LightFrame::World;
    session.apply(SetLight{0, light.direction, light.irradiance, other});
    const ImageRGBA switched = render(session);
    EXPECT_LT(meanAbsDifference(switched, base), 0.01);
    EXPECT_EQ(session.state().scene().lights[0].frame, other);
}

// A scene with a glTF mesh (the tiled floor of vessel-on-tiles) renders in the viewer; moving the
// light renders again with the meshes' hierarchy kept from the first frame.
TEST_F(ViewSessionTest, MeshScenesRenderAndKeepTheirHierarchyWhileEdited) {
    ViewSession session = makeSession(samplePath("vessel-on-tiles.scene"));
    const ImageRGBA first = render(session);
    EXPECT_EQ(session.lastResult().meshTriangles, 2u);
    EXPECT_GT(session.lastResult().bvhBuildMs, 0.0);
    // The tiles: the floor in the bottom rows is light and dark in turn.
    double lo = 1e9, hi = -1e9;
    for (int x = 0; x < first.width; ++x) {
        const double l = mean(first, double(x) / first.width, 0.9, double(x + 1) / first.width, 1.0);
        lo = std::min(lo, l);
        hi = std::max(hi, l);
    }
    EXPECT_GT(hi, 3.0 * lo) << "no tiles on the floor";
    const Light light = session.state().scene().lights.at(0);
    session.apply(SetLight{0, light.direction, light.irradiance * 0.5, light.frame});
    const ImageRGBA dimmer = render(session);
    EXPECT_GT(meanAbsDifference(dimmer, first), 1e-3);
    EXPECT_EQ(session.lastResult().bvhBuildMs, 0.0) << "the hierarchy was built again";
}

TEST_F(ViewSessionTest, PerturbationCameraAndClipChangeThePicture) {
    ViewSession session = makeSession(samplePath("fig5-perturbed.scene"), 16);
    const ImageRGBA base = render(session);
    const Shape* shape = findShape(const_cast<Node&>(session.state().scene().objects[0].root), 0);
    ASSERT_NE(shape, nullptr);
    ASSERT_FALSE(shape->perturbations.empty());
    session.apply(SetPerturbation{0, 0, 0, 0.0});
    EXPECT_EQ(findShape(const_cast<Node&>(session.state().scene().objects[0].root), 0)->perturbations[0].factor, 0.0);
    const ImageRGBA flat = render(session);
    EXPECT_GT(meanAbsDifference(flat, base), 1e-3);
    EXPECT_THROW(session.apply(SetPerturbation{0, 0, 99, 1.0}), std::invalid_argument);

    ClipPlane clip;
    clip.enabled = true;
    clip.normal = {0.0, 1.0, 0.0};
    clip.offset = 0.5;  // cuts the top off the blob
    session.apply(SetClip{clip});
    const ImageRGBA cut = render(session);
    EXPECT_GT(meanAbsDifference(cut, flat), 1e-3);

    // Orbit moves the picture; reset brings back the file's camera (and so the same picture).
    session.apply(Orbit{0.6, 0.0});
    EXPECT_TRUE(session.state().cameraMoved());
    const ImageRGBA turned = render(session);
    EXPECT_GT(meanAbsDifference(turned, cut), 1e-3);
    session.apply(ResetCamera{});
    EXPECT_LT(meanAbsDifference(render(session), cut), 1e-6);
}

TEST_F(ViewSessionTest, RefinesWhileStillAndLowersWhileMoving) {
    ViewSession session = makeSession(samplePath("fig4-ellipsoid.scene"), 8);
    ViewSettings vs = session.state().settings();
    vs.refine = true;
    vs.refineLevels = 1;
    vs.movingScale = 0.5;
    session.apply(SetViewSettings{vs});
    ASSERT_TRUE(session.frame());
    EXPECT_EQ(session.quality().mode, FrameMode::Refining);
    EXPECT_EQ(session.lastResult().planes, 8);
    // The frame's time, section by section, for the panel (where the queue has timestamps).
    ASSERT_EQ(session.lastResult().sections.size(), 7u);
    if (session.lastResult().gpuTimeAvailable())
        for (const PassTime& section : session.lastResult().sections) EXPECT_GE(section.ms, 0.0) << section.name;
    ASSERT_TRUE(session.frame());
    EXPECT_EQ(session.quality().mode, FrameMode::Refined);
    EXPECT_EQ(session.lastResult().planes, 16);
    EXPECT_NE(session.quality().status.find("refined"), std::string::npos) << session.quality().status;
    EXPECT_FALSE(session.frame());  // converged: nothing more to do

    session.setMoving(true);
    session.apply(Orbit{0.1, 0.0});
    ASSERT_TRUE(session.frame());
    EXPECT_EQ(session.quality().mode, FrameMode::Moving);
    EXPECT_EQ(session.image().width, 32);  // half resolution while moving
    EXPECT_NE(session.quality().status.find("moving"), std::string::npos) << session.quality().status;
}

TEST_F(ViewSessionTest, WatchedFileReloadsAndKeepsTheLastGoodSceneOnErrors) {
    const fs::path dir = scratchDir("watch");
    const fs::path file = dir / "watched.scene";
    fs::copy_file(samplePath("fig4-ellipsoid.scene"), file);
    ViewSession session = makeSession(file.string(), 8);
    EXPECT_FALSE(session.pollFile());
    render(session);

    auto rewrite = [&](const std::string& text) {
        // A different size, so that the change is seen even within one time-stamp tick.
        std::ofstream(file, std::ios::trunc) << text;
    };
    std::stringstream original;
    original << std::ifstream(samplePath("fig4-ellipsoid.scene")).rdbuf();

    rewrite(original.str() + "\nobject broken {\n  material nosuch\n  sphere { center 0 0 0 radius 1 }\n}\n");
    ASSERT_TRUE(session.pollFile());
    EXPECT_TRUE(session.parseFailed());
    ASSERT_FALSE(session.diagnostics().empty());
    // file:line:col of the unknown material
    EXPECT_NE(session.diagnostics()[0].find("watched.scene:"), std::string::npos) << session.diagnostics()[0];
    EXPECT_EQ(session.state().scene().objects.size(), 2u);  // the last good scene stays
    EXPECT_FALSE(session.frame());                          // and is not re-rendered

    std::string changed = original.str();
    changed.replace(changed.find("irradiance 3 3 3"), 16, "irradiance 1 1 1  ");
    rewrite(changed);
    ASSERT_TRUE(session.pollFile());
    EXPECT_FALSE(session.parseFailed());
    EXPECT_DOUBLE_EQ(session.state().scene().lights[0].irradiance.x, 1.0);
    EXPECT_TRUE(session.frame());
    fs::remove_all(dir);
}

// The edited scene is saved in canonical form beside the opened one, never over a file, and loads
// back to the scene the viewer shows (the clipping plane and view settings are not part of it).
TEST_F(ViewSessionTest, SavesTheEditedSceneSoThatItLoadsBack) {
    const fs::path dir = scratchDir("save");
    const fs::path file = dir / "blob.scene";
    fs::copy_file(samplePath("fig5-perturbed.scene"), file);
    SyntaxTree source;
    LoadResult loaded = loadSceneFile(file.string(), {setArgument("slices=16")}, &source);
    ASSERT_TRUE(loaded.ok());
    ViewState state(*loaded.scene);
    EXPECT_THROW(state.sceneText(), std::runtime_error);  // nothing to write the edits into yet
    state.setSource(source);
    // Unedited, the text is the file's canonical form with its override.
    EXPECT_EQ(state.sceneText(), formatSyntax(source));

    Material glass = state.scene().materials[0];
    glass.ior = 1.31;
    glass.absorption = {0.5, 0.25, 0.125};
    state.apply(SetMaterial{0, glass});
    Material floor = state.scene().materials[1];
    floor.albedo = {0.5, 0.6, 0.7};
    state.apply(SetMaterial{1, floor});
    const Light& light = state.scene().lights[0];
    state.apply(SetLight{0, light.direction, {1.5, 2.0, 2.5}, LightFrame::World});  // frame converted
    state.apply(SetPerturbation{0, 0, 1, -0.25});
    state.apply(SetSlices{20});
    state.apply(Orbit{0.2, 0.1});
    state.apply(SetClip{ClipPlane{true, {1, 0, 0}, 0.1, true}});  // not saved

    ViewSession session(context(), std::move(state), file.string());
    const std::string first = session.saveScene();
    EXPECT_EQ(fs::path(first), dir / "blob-edited.scene");
    const std::string second = session.saveScene();
    EXPECT_EQ(fs::path(second), dir / "blob-edited-2.scene");
    EXPECT_THROW(session.saveScene(file.string()), std::runtime_error);   // the opened scene
    EXPECT_THROW(session.saveScene(first), std::runtime_error);           // an existing file
    EXPECT_THROW(session.saveScene((dir / "no-such-dir" / "x.scene").string()), std::runtime_error);
    const std::string typed = (dir / "typed.scene").string();
    EXPECT_EQ(session.saveScene(typed), typed);

    // The saved text is canonical: formatting it again changes nothing.
    std::stringstream text;
    text << std::ifstream(first).rdbuf();
    EXPECT_EQ(formatSceneText(text.str(), first), text.str());
    // The file itself is untouched.
    std::stringstream original, opened;
    original << std::ifstream(samplePath("fig5-perturbed.scene")).rdbuf();
    opened << std::ifstream(file).rdbuf();
    EXPECT_EQ(opened.str(), original.str());

    const Scene want = session.state().editedScene();
    const Scene got = loadScene(typed);
    ASSERT_EQ(got.materials.size(), want.materials.size());
    for (std::size_t i = 0; i < want.materials.size(); ++i) {
        EXPECT_EQ(got.materials[i].ior, want.materials[i].ior);
        EXPECT_EQ(got.materials[i].absorption, want.materials[i].absorption);
        EXPECT_EQ(got.materials[i].albedo, want.materials[i].albedo);
        EXPECT_EQ(got.materials[i].schlick, want.materials[i].schlick);
        EXPECT_EQ(got.materials[i].roughness, want.materials[i].roughness);
    }
    EXPECT_EQ(got.materials[0].ior, 1.31);
    ASSERT_EQ(got.lights.size(), 1u);
    EXPECT_EQ(got.lights[0].frame, LightFrame::World);
    EXPECT_EQ(got.lights[0].irradiance, glm::dvec3(1.5, 2.0, 2.5));
    EXPECT_LT(glm::length(got.lights[0].direction - want.lights[0].direction), 1e-12);
    EXPECT_LT(glm::length(got.camera.eye - want.camera.eye), 1e-12);
    EXPECT_LT(glm::length(got.camera.target - want.camera.target), 1e-12);
    EXPECT_EQ(got.camera.fov, want.camera.fov);
    EXPECT_NE(got.camera.eye, loaded.scene->camera.eye);  // the orbit is saved
    EXPECT_EQ(got.render.slices, 20);
    EXPECT_EQ(got.render.width, want.render.width);
    ASSERT_EQ(got.objects.size(), want.objects.size());
    const Shape& blob = got.objects[0].root.shape;
    ASSERT_EQ(blob.perturbations.size(), 3u);
    EXPECT_EQ(blob.perturbations[1].factor, -0.25);
    EXPECT_EQ(blob.perturbations[0].factor, want.objects[0].root.shape.perturbations[0].factor);
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) EXPECT_EQ(blob.q.m[i][j], want.objects[0].root.shape.q.m[i][j]);
    // No clipping plane in the saved scene: the blob's tree is its one shape still.
    EXPECT_EQ(got.objects[0].root.op, NodeOp::Shape);
    fs::remove_all(dir);
}

// The command line's overrides are applied again when the watched file reloads.
TEST_F(ViewSessionTest, ReloadsKeepTheOverrides) {
    const std::vector<Override> overrides = {setArgument("light.0.irradiance=2,2,2"), setArgument("camera.fov=30")};
    SyntaxTree source;
    LoadResult loaded = loadSceneFile(samplePath("fig4-ellipsoid.scene"), overrides, &source);
    ASSERT_TRUE(loaded.ok());
    ViewState state(*loaded.scene);
    state.setSource(source);
    ViewSession session(context(), std::move(state), samplePath("fig4-ellipsoid.scene"));
    session.setOverrides(overrides);
    session.reload();
    ASSERT_FALSE(session.parseFailed());
    EXPECT_EQ(session.state().scene().lights[0].irradiance, glm::dvec3(2.0));
    EXPECT_EQ(session.state().scene().camera.fov, 30.0);
    EXPECT_NE(session.state().sceneText().find("fov 30"), std::string::npos);
}

// A scene the language would refuse is not saved: turned round, the camera faces a world light.
TEST_F(ViewSessionTest, RefusesToSaveASceneThatWouldNotLoad) {
    SyntaxTree source;
    LoadResult loaded = loadSceneFile(samplePath("fig4-ellipsoid.scene"), {}, &source);
    ASSERT_TRUE(loaded.ok());
    ViewState state(*loaded.scene);
    state.setSource(source);
    state.apply(Orbit{M_PI, 0.0});
    try {
        state.sceneText();
        ADD_FAILURE() << "saved a scene whose light travels towards the camera";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("would not load: light travels towards the camera"), std::string::npos)
            << e.what();
    }
}

}  // namespace
}  // namespace caustica::test

namespace caustica::test {
namespace {

using namespace caustica::view;

// A coated material's coat and subsurface flag are edited (the viewer's material panel) and saved
// into the scene text, which loads back with them; a subsurface flag without a coat is refused.
TEST(ViewStateLayered, SavesCoatAndSubsurfaceEdits) {
    const std::string text = "light { direction 0 -1 -1 irradiance 1 1 1 }\n"
                             "material m { albedo 0.7 0.05 0.05  coat 1.5 }\n"
                             "object o { material m  sphere { center 0 0 0  radius 1 } }\n";
    SyntaxTree source;
    LoadResult loaded = parseSceneText(text, "t.scene", {}, &source);
    ASSERT_TRUE(loaded.ok());
    ViewState state(*loaded.scene);
    state.setSource(source);
    Material m = state.scene().materials[0];
    m.coat = 1.8;
    m.subsurface = true;
    state.apply(SetMaterial{0, m});
    const LoadResult back = parseSceneText(state.sceneText(), "edited.scene");
    ASSERT_TRUE(back.ok()) << state.sceneText();
    EXPECT_EQ(back.scene->materials[0].coat, 1.8);
    EXPECT_TRUE(back.scene->materials[0].subsurface);
    m.coat = 0.0;
    EXPECT_THROW(state.apply(SetMaterial{0, m}), std::invalid_argument);
}

// A metal's reflectance is edited and saved; one outside [0, 1] is refused.
TEST(ViewStateMetal, SavesMetalEdits) {
    const std::string text = "light { direction 0 -1 -1 irradiance 1 1 1 }\n"
                             "material m { metal 0.9 0.9 0.9 }\n"
                             "object o { material m  sphere { center 0 0 0  radius 1 } }\n";
    SyntaxTree source;
    LoadResult loaded = parseSceneText(text, "t.scene", {}, &source);
    ASSERT_TRUE(loaded.ok());
    ViewState state(*loaded.scene);
    state.setSource(source);
    Material m = state.scene().materials[0];
    m.metal = glm::dvec3(0.95, 0.64, 0.54);
    state.apply(SetMaterial{0, m});
    const LoadResult back = parseSceneText(state.sceneText(), "edited.scene");
    ASSERT_TRUE(back.ok()) << state.sceneText();
    EXPECT_EQ(back.scene->materials[0].metal, glm::dvec3(0.95, 0.64, 0.54));
    m.metal = glm::dvec3(1.5, 0.5, 0.5);
    EXPECT_THROW(state.apply(SetMaterial{0, m}), std::invalid_argument);
}

// A medium's scattering, phase and emission are edited live and saved into the scene text, which
// loads back with them; a phase outside (-1, 1) is refused.
TEST(ViewStateMedia, SavesScatteringAndPhaseEdits) {
    const std::string text = "light { direction 0 -1 -1 irradiance 1 1 1 }\n"
                             "material m { ior 1.33  scattering 1 1 1 }\n"
                             "object o { material m  sphere { center 0 0 0  radius 1 } }\n";
    SyntaxTree source;
    LoadResult loaded = parseSceneText(text, "t.scene", {}, &source);
    ASSERT_TRUE(loaded.ok());
    ViewState state(*loaded.scene);
    state.setSource(source);
    Material m = state.scene().materials[0];
    m.scattering = glm::dvec3(2.0, 1.5, 0.5);
    m.phase = 0.6;
    m.emission = glm::dvec3(0.1, 0.0, 0.0);
    state.apply(SetMaterial{0, m});
    const LoadResult back = parseSceneText(state.sceneText(), "edited.scene");
    ASSERT_TRUE(back.ok()) << state.sceneText();
    EXPECT_EQ(back.scene->materials[0].scattering, glm::dvec3(2.0, 1.5, 0.5));
    EXPECT_EQ(back.scene->materials[0].phase, 0.6);
    EXPECT_EQ(back.scene->materials[0].emission, glm::dvec3(0.1, 0.0, 0.0));
    m.phase = 1.0;
    EXPECT_THROW(state.apply(SetMaterial{0, m}), std::invalid_argument);
}

}  // namespace
}  // namespace caustica::test
