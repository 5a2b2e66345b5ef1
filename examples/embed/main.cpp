// Caustica as a library: renders a scene file, then a scene built in code, each to an EXR file.
//
//   caustica_embed SCENE OUTDIR [key=value...]
//
// The key=value settings are those of `caustica render --set` (width=32 height=24 slices=16) and
// apply to both scenes. For each image it prints its file, size and mean radiance.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/dsl/quadrics.hpp>
#include <caustica/image.hpp>
#include <caustica/renderer.hpp>
#include <caustica/vk/context.hpp>

namespace {

// A glass sphere over a floor, the scene model filled in field by field (what a scene file's
// statements give, world space, metres).
caustica::Scene glassSphereScene() {
    using glm::dvec3;
    caustica::Scene scene;
    scene.name = "glass-sphere";
    scene.camera.eye = dvec3(0.0, 1.4, 3.0);
    scene.camera.target = dvec3(0.0, 0.4, 0.0);
    scene.camera.fov = 40.0;
    // The direction the light travels: away from the camera, as the sweep needs.
    scene.lights.push_back({.direction = glm::normalize(dvec3(-0.3, -1.0, -0.5)), .irradiance = dvec3(3.0)});
    scene.environment = dvec3(0.05, 0.06, 0.08);
    scene.bounds = {.min = dvec3(-2.0, -0.05, -2.0), .max = dvec3(2.0, 1.5, 2.0), .given = true};

    // Transparent where it has an index of refraction; opaque materials are the light's receivers.
    const caustica::Material glass{
        .name = "glass", .transparent = true, .ior = 1.5, .absorption = dvec3(0.1, 0.05, 0.02), .roughness = 0.02};
    const caustica::Material stone{.name = "stone", .albedo = dvec3(0.8), .schlick = 0.2};
    scene.materials = {glass, stone};

    // Shapes are world-space quadrics, inside where F > 0; a sphere or an ellipsoid carries its box.
    const dvec3 center(0.0, 0.5, 0.0);
    const double radius = 0.4;
    caustica::Node sphere;
    sphere.shape.kind = caustica::ShapeKind::Sphere;
    sphere.shape.q = caustica::quadrics::sphere(center, radius);
    sphere.shape.bounded = true;
    sphere.shape.boxMin = center - radius;
    sphere.shape.boxMax = center + radius;
    caustica::Node floor;  // the half-space below y = 0, clipped by the bounds
    floor.shape.kind = caustica::ShapeKind::Plane;
    floor.shape.q = caustica::quadrics::plane(dvec3(0.0), dvec3(0.0, 1.0, 0.0));
    // Material indices into scene.materials; where objects overlap, the later one wins.
    scene.objects = {{.name = "floor", .material = 1, .root = floor}, {.name = "sphere", .material = 0, .root = sphere}};
    return scene;
}

// Renders `scene` and writes OUTDIR/<scene name>.exr (linear radiance).
void renderToFile(caustica::Renderer& renderer, const caustica::Scene& scene, const std::filesystem::path& outdir) {
    caustica::RenderOptions options;
    options.progress = [](int done, int planes) { std::fprintf(stderr, "\r%d/%d planes", done, planes); };
    const caustica::RenderResult result = renderer.render(scene, options);
    std::fprintf(stderr, "\n");

    const caustica::ImageRGBA& image = result.image;  // linear RGBA floats, top row first
    double sum = 0.0;
    for (std::size_t i = 0; i < image.pixels.size(); i += 4)
        sum += image.pixels[i] + image.pixels[i + 1] + image.pixels[i + 2];
    const double mean = sum / (3.0 * double(image.width) * double(image.height));

    const std::filesystem::path file = outdir / (scene.name + ".exr");
    caustica::writeImage(file.string(), image);
    std::printf("%s: %dx%d, %d planes, mean radiance %.6f\n", file.string().c_str(), image.width, image.height,
                result.planes, mean);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: %s SCENE OUTDIR [key=value...]\n", argv[0]);
        return 2;
    }
    const std::vector<std::string> settings(argv + 3, argv + argc);

    // The scene file: every diagnostic is printed as file:line:col: error: message.
    caustica::LoadResult loaded = caustica::loadSceneFile(argv[1]);
    for (const caustica::Diagnostic& d : loaded.diagnostics) std::fprintf(stderr, "%s\n", d.str().c_str());
    if (!loaded.ok()) return 2;

    std::vector<caustica::Scene> scenes{std::move(*loaded.scene), glassSphereScene()};
    try {
        for (caustica::Scene& scene : scenes)
            for (const std::string& setting : settings) caustica::applyOverride(scene, setting);
    } catch (const std::invalid_argument& e) {  // an unknown key or a value out of range
        std::fprintf(stderr, "error: %s\n", e.what());
        return 2;
    }

    try {
        std::filesystem::create_directories(argv[2]);
        // One context and one renderer for both scenes: the renderer keeps its pipelines.
        caustica::vk::Context context;  // CAUSTICA_VALIDATE=1 turns the validation layer on
        caustica::Renderer renderer(context);
        for (const caustica::Scene& scene : scenes) renderToFile(renderer, scene, argv[2]);
        if (context.validationMessageCount() > 0) {
            for (const caustica::vk::ValidationMessage& m : context.validationMessages())
                std::fprintf(stderr, "validation: %s\n", m.text.c_str());
            return 1;
        }
    } catch (const caustica::ResourceError& e) {  // too large for the device: e.setting() is the one to lower
        std::fprintf(stderr, "error: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {  // no Vulkan device, a device failure, an unwritable file
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
    return 0;
}
