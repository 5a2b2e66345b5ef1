// A scene model built by an embedding program, not parsed: invalid models are refused with a
// typed exception naming the field, before anything reaches the GPU; the host never aborts.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

#include <caustica/dsl/parser.hpp>
#include <caustica/pack.hpp>
#include <caustica/renderer.hpp>

#include "mesh_test.hpp"
#include "vk_test.hpp"

using namespace caustica;

namespace {

Scene validScene() {
    return parseScene(R"(
render { width 16 height 12 slices 4 }
camera { eye 0 1 2  target 0 0 0  up 0 1 0  fov 40 }
light { direction 0 -1 -0.2  irradiance 1 1 1 }
material glass { ior 1.5 }
material floor { albedo 0.5 0.5 0.5 }
object ball { material glass  sphere { center 0 0.3 0  radius 0.2 } }
object floor { material floor  plane { point 0 0 0  normal 0 1 0 } }
)",
                      "model.scene");
}

void expectRefused(const std::function<void(Scene&)>& spoil, const std::string& mentions) {
    Scene s = validScene();
    spoil(s);
    try {
        checkSceneModel(s);
        ADD_FAILURE() << "accepted a model that should mention '" << mentions << "'";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find(mentions), std::string::npos) << e.what();
    }
}

}  // namespace

TEST(SceneModel, ParsedScenesPass) { EXPECT_NO_THROW(checkSceneModel(validScene())); }

TEST(SceneModel, RefusesEachKindOfBadValue) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    expectRefused([](Scene& s) { s.render.width = 0; }, "render.width");
    expectRefused([](Scene& s) { s.render.height = -2; }, "render.height");
    expectRefused([](Scene& s) { s.render.slices = -3; }, "render.slices");
    expectRefused([&](Scene& s) { s.render.filter = nan; }, "render.filter");
    expectRefused([](Scene& s) { s.render.lightScale = 0.0; }, "render.lightScale");
    expectRefused([](Scene& s) { s.camera.fov = 180.0; }, "camera.fov");
    expectRefused([](Scene& s) { s.camera.target = s.camera.eye; }, "same point");
    expectRefused([](Scene& s) { s.camera.up = s.camera.target - s.camera.eye; }, "camera.up");
    expectRefused([](Scene& s) { s.lights.resize(9, s.lights[0]); }, "at most 8 lights");
    expectRefused([](Scene& s) { s.lights[0].direction = {0, 0, 0}; }, "no direction");
    expectRefused([](Scene& s) { s.lights[0].direction = {0, 1, 1}; }, "viewer's hemisphere");
    expectRefused([](Scene& s) { s.lights[0].irradiance = {1, -1, 1}; }, "irradiance");
    expectRefused([&](Scene& s) { s.environment = {nan, 0, 0}; }, "environment");
    expectRefused([](Scene& s) { s.bounds.min = s.bounds.max; }, "bounds.min");
    expectRefused([](Scene& s) { s.materials[0].ior = -1.0; }, "ior");
    expectRefused([](Scene& s) { s.materials[1].albedo = {2, 0, 0}; }, "albedo");
    expectRefused([](Scene& s) { s.materials[1].roughness = 0.0; }, "roughness");
    expectRefused([](Scene& s) { s.objects[0].material = 7; }, "names material 7");
    expectRefused([&](Scene& s) { s.objects[0].root.shape.q.m[0][0] = nan; }, "coefficient");
    expectRefused([](Scene& s) { s.objects[0].root.shape.q.m[3][3] = 1e300; }, "coefficient");
    expectRefused(
        [](Scene& s) {
            s.objects[0].root.op = NodeOp::Union;
            s.objects[0].root.children.clear();
        },
        "without operands");
}

// Meshes built in code: bad models are refused by name too.
TEST(SceneModel, RefusesBadMeshes) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    auto withMesh = [](const std::function<void(Mesh&, TriangleMesh&)>& spoil) {
        return [spoil](Scene& s) {
            TriangleMesh model = test::floorModel(1.0);
            Mesh mesh = test::meshOf("plate", model);
            spoil(mesh, model);
            mesh.model = std::make_shared<const TriangleMesh>(std::move(model));
            s.meshes.push_back(std::move(mesh));
        };
    };
    Scene good = validScene();
    withMesh([](Mesh&, TriangleMesh&) {})(good);
    EXPECT_NO_THROW(checkSceneModel(good));
    expectRefused(withMesh([](Mesh& m, TriangleMesh&) { m.material = 0; }), "not an opaque material");
    expectRefused(withMesh([](Mesh& m, TriangleMesh&) { m.material = 5; }), "not an opaque material");
    expectRefused(withMesh([&](Mesh&, TriangleMesh& t) { t.triangles[1].position[2].y = float(nan); }), "triangle 1");
    expectRefused(withMesh([](Mesh&, TriangleMesh& t) { t.triangles[0].material = 3; }), "names material 3");
    expectRefused(withMesh([](Mesh&, TriangleMesh& t) { t.materials[0].baseColor = {0, 2, 0}; }), "base colour");
    expectRefused(withMesh([](Mesh&, TriangleMesh& t) { t.materials[0].texture = 0; }), "names texture 0");
    expectRefused(withMesh([](Mesh&, TriangleMesh& t) {
                      t.textures.push_back(test::checkerTexture(2, 2));
                      t.textures[0].rgba.pop_back();
                  }),
                  "texture 0 is 4x4");
    expectRefused([](Scene& s) {
        Mesh m = test::meshOf("empty", test::floorModel(1.0));
        m.model.reset();
        s.meshes.push_back(m);
    }, "no model");
}

class SceneModelRender : public test::VulkanTest {};

// The renderer refuses a bad model with the same exception, and stays usable afterwards.
TEST_F(SceneModelRender, RendererThrowsAndRecovers) {
    Renderer renderer(context());
    Scene bad = validScene();
    bad.render.width = 0;
    EXPECT_THROW(renderer.render(bad), std::invalid_argument);
    const RenderResult ok = renderer.render(validScene());
    EXPECT_EQ(ok.image.width, 16);
    for (float v : ok.image.pixels) ASSERT_TRUE(std::isfinite(v));
}
