// Packing of scene models into the shader's buffers, and the CPU evaluator of F' and its gradient.
#include <gtest/gtest.h>

#include <random>

#include <caustica/evaluate.hpp>
#include <caustica/pack.hpp>

using namespace caustica;

namespace {

// F = 1 - |x - c|^2 / r^2 as a symmetric matrix.
Quadric sphereQuadric(glm::dvec3 c, double r) {
    Quadric q;
    const double k = 1.0 / (r * r);
    for (int i = 0; i < 3; ++i) {
        q.m[i][i] = -k;
        q.m[3][i] = q.m[i][3] = c[i] * k;
    }
    q.m[3][3] = 1.0 - glm::dot(c, c) * k;
    return q;
}

Node sphereNode(glm::dvec3 c, double r, std::vector<Perturbation> perturbations = {}) {
    Node n;
    n.op = NodeOp::Shape;
    n.shape.kind = ShapeKind::Sphere;
    n.shape.q = sphereQuadric(c, r);
    n.shape.bounded = true;
    n.shape.boxMin = c - glm::dvec3(r);
    n.shape.boxMax = c + glm::dvec3(r);
    n.shape.perturbations = std::move(perturbations);
    return n;
}

Node tree(NodeOp op, std::vector<Node> children) {
    Node n;
    n.op = op;
    n.children = std::move(children);
    return n;
}

Scene twoObjectScene() {
    Scene s;
    Material m;
    m.name = "glass";
    m.transparent = true;
    m.ior = 1.5;
    s.materials.push_back(m);
    Object a;
    a.name = "a";
    a.material = 0;
    Perturbation p1{0.8, ShapeKind::Sphere, sphereQuadric({0.3, 0.0, 0.0}, 0.4), {}};
    Perturbation p2{-0.5, ShapeKind::Sphere, sphereQuadric({0.0, 0.2, 0.1}, 0.3), {}};
    a.root = sphereNode({0.0, 0.0, 0.0}, 0.5, {p1, p2});
    Object b;
    b.name = "b";
    b.material = 0;
    b.root = tree(NodeOp::Subtract, {tree(NodeOp::Union, {sphereNode({1, 0, 0}, 0.5), sphereNode({1.6, 0, 0}, 0.5)}),
                                     sphereNode({1.3, 0, 0}, 0.3)});
    s.objects = {a, b};
    s.lights.push_back(Light{});  // straight down, away from the default camera
    return s;
}

}  // namespace

TEST(Pack, FlatPostfixProgramsAndTables) {
    const PackedScene p = packScene(twoObjectScene());
    ASSERT_EQ(p.shapes.size(), 4u);
    ASSERT_EQ(p.perturbations.size(), 2u);
    ASSERT_EQ(p.objects.size(), 2u);
    ASSERT_EQ(p.materials.size(), 1u);
    EXPECT_EQ(p.objects[0].firstNode, 0u);
    EXPECT_EQ(p.objects[0].nodeCount, 1u);
    EXPECT_EQ(p.objects[1].firstNode, 1u);
    EXPECT_EQ(p.objects[1].nodeCount, 5u);
    EXPECT_EQ(p.objects[1].material, 0u);
    const std::uint32_t expected[] = {gpu::NODE_SHAPE, gpu::NODE_SHAPE, gpu::NODE_SHAPE, gpu::NODE_UNION,
                                      gpu::NODE_SHAPE, gpu::NODE_SUBTRACT};
    ASSERT_EQ(p.nodes.size(), 6u);
    for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(p.nodes[i].opcode, expected[i]) << i;
    EXPECT_EQ(p.shapes[0].firstPerturbation, 0u);
    EXPECT_EQ(p.shapes[0].perturbationCount, 2u);
    EXPECT_FLOAT_EQ(p.perturbations[1].factor, -0.5f);
    EXPECT_FLOAT_EQ(p.materials[0].ior, 1.5f);
    // The union's box covers both spheres (up to x = 2.1), the subtraction keeps its first
    // operand's box, and the default bounds (-2..2) clip it.
    EXPECT_FLOAT_EQ(p.objects[1].boxMin.x, 0.5f);
    EXPECT_FLOAT_EQ(p.objects[1].boxMax.x, 2.0f);
    EXPECT_FLOAT_EQ(p.objects[1].boxMax.y, 0.5f);
}

TEST(Pack, OpaqueMaterialHasNoIndex) {
    Scene s = twoObjectScene();
    s.materials[0].transparent = false;
    s.materials[0].albedo = {0.2, 0.4, 0.6};
    s.materials[0].schlick = 0.1;
    const PackedScene p = packScene(s);
    EXPECT_EQ(p.materials[0].ior, 0.0f);
    EXPECT_FLOAT_EQ(p.materials[0].albedo.y, 0.4f);
    EXPECT_FLOAT_EQ(p.materials[0].schlick, 0.1f);
}

TEST(Pack, TooDeepTreeIsRefused) {
    Scene s = twoObjectScene();
    // A right-leaning chain needs one stack slot per level.
    Node n = sphereNode({0, 0, 0}, 0.1);
    for (int i = 0; i < int(gpu::CSG_STACK) + 1; ++i) n = tree(NodeOp::Union, {sphereNode({0, 0, 0}, 0.1), n});
    s.objects[0].root = n;
    EXPECT_THROW(packScene(s), std::invalid_argument);
}

TEST(Evaluate, SphereValuesAndGradient) {
    const gpu::mat4 q(sphereQuadric({1.0, 2.0, 3.0}, 2.0).m);
    const FieldSample centre = evaluateQuadric(q, {1.0, 2.0, 3.0});
    EXPECT_NEAR(centre.value, 1.0, 1e-6);
    EXPECT_NEAR(glm::length(centre.gradient), 0.0, 1e-6);
    const FieldSample surface = evaluateQuadric(q, {3.0, 2.0, 3.0});
    EXPECT_NEAR(surface.value, 0.0, 1e-6);
    // grad F = -2 (x - c) / r^2 = (-1, 0, 0) here.
    EXPECT_NEAR(surface.gradient.x, -1.0, 1e-6);
    EXPECT_NEAR(evaluateQuadric(q, {1.0, 2.0, 7.0}).value, -3.0, 1e-5);
}

TEST(Evaluate, PerturbedGradientMatchesFiniteDifferences) {
    const PackedScene p = packScene(twoObjectScene());
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-0.7, 0.7);
    int perturbed = 0;
    for (int i = 0; i < 200; ++i) {
        const glm::dvec3 x(u(rng), u(rng), u(rng));
        const FieldSample f = evaluateShape(p, 0, x);
        const FieldSample base = evaluateQuadric(p.shapes[0].q, x);
        if (std::abs(f.value - base.value) > 1e-6) ++perturbed;
        const double h = 1e-4;
        for (int k = 0; k < 3; ++k) {
            glm::dvec3 a = x, b = x;
            a[k] -= h;
            b[k] += h;
            const double fd = (evaluateShape(p, 0, b).value - evaluateShape(p, 0, a).value) / (2 * h);
            EXPECT_NEAR(f.gradient[k], fd, 1e-4) << "point " << i << " axis " << k;
        }
    }
    EXPECT_GT(perturbed, 20);  // the samples really exercise the perturbations
}

TEST(Evaluate, PerturbationAddsQCubed) {
    const PackedScene p = packScene(twoObjectScene());
    const glm::dvec3 x(0.3, 0.0, 0.0);  // centre of the first perturbing sphere: Q = 1
    const double base = evaluateQuadric(p.shapes[0].q, x).value;
    const double q2 = evaluateQuadric(p.perturbations[1].q, x).value;
    const double expected = base + 0.8 * 1.0 + (q2 > 0 ? -0.5 * q2 * q2 * q2 : 0.0);
    EXPECT_NEAR(evaluateShape(p, 0, x).value, expected, 1e-6);
}

TEST(Evaluate, CsgAtChosenPoints) {
    const PackedScene p = packScene(twoObjectScene());
    const glm::dvec3 lo(-2.0), hi(2.0);
    EXPECT_GT(evaluateObject(p, 1, {0.7, 0, 0}).value, 0.0);   // in the first sphere only
    EXPECT_GT(evaluateObject(p, 1, {1.85, 0, 0}).value, 0.0);  // in the second sphere only
    EXPECT_LT(evaluateObject(p, 1, {1.3, 0, 0}).value, 0.0);   // carved out by the subtraction
    EXPECT_LT(evaluateObject(p, 1, {1.3, 0.45, 0}).value, 0.0);  // outside everything
    EXPECT_EQ(classifyPoint(p, lo, hi, {0.7, 0, 0}), 1);
    EXPECT_EQ(classifyPoint(p, lo, hi, {0.0, 0, 0}), 0);
    EXPECT_EQ(classifyPoint(p, lo, hi, {1.3, 0, 0}), -1);
    // Outside the bounds nothing exists.
    EXPECT_EQ(classifyPoint(p, glm::dvec3(0.8), glm::dvec3(2.0), {0.0, 0, 0}), -1);
}

TEST(Evaluate, LaterObjectWins) {
    Scene s = twoObjectScene();
    s.objects[1].root = sphereNode({0.0, 0.0, 0.0}, 0.2);  // inside object a
    const PackedScene p = packScene(s);
    EXPECT_EQ(classifyPoint(p, glm::dvec3(-2), glm::dvec3(2), {0.0, 0.0, 0.0}), 1);
    EXPECT_EQ(classifyPoint(p, glm::dvec3(-2), glm::dvec3(2), {-0.4, 0.0, 0.0}), 0);
}

TEST(FrameParams, CameraBasisDepthRangeAndLightGrid) {
    Scene s = twoObjectScene();
    s.camera.eye = {0, 1, 4};
    s.camera.target = {0, 0, 0};
    s.render.width = 64;
    s.render.height = 48;
    s.render.slices = 17;
    s.bounds.min = glm::dvec3(-1);
    s.bounds.max = glm::dvec3(1);
    Light l;
    l.direction = glm::normalize(glm::dvec3(0, -1, -1));
    s.lights = {l};
    const gpu::FrameParams f = makeFrameParams(s);
    const glm::vec3 r(f.right), u(f.up), w(f.forward);
    EXPECT_NEAR(glm::dot(r, u), 0.0, 1e-6);
    EXPECT_NEAR(glm::dot(r, w), 0.0, 1e-6);
    EXPECT_NEAR(glm::length(w), 1.0, 1e-6);
    EXPECT_GT(u.y, 0.0f);
    // Planes span the bounds' depth range exactly.
    for (int i = 0; i < 8; ++i) {
        const glm::vec3 c((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1);
        const float z = glm::dot(c - glm::vec3(f.eye), w);
        EXPECT_GE(z, f.firstPlaneDepth - 1e-4f);
        EXPECT_LE(z, f.firstPlaneDepth + f.planeSpacing * (f.planeCount - 1) + 1e-4f);
    }
    // The light's grid, sheared along the light, covers every point of the bounds on its plane.
    const glm::vec2 origin = f.lights[0].gridOrigin, shear = f.lights[0].gridShear;
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u01(-1.0f, 1.0f);
    for (int i = 0; i < 2000; ++i) {
        const glm::vec3 p(u01(rng), u01(rng), u01(rng));
        const glm::vec3 d = p - glm::vec3(f.eye);
        const float plane = (glm::dot(d, w) - f.firstPlaneDepth) / f.planeSpacing;
        const float gx = (glm::dot(d, r) - origin.x - plane * shear.x) / f.lightTexel.x;
        const float gy = (glm::dot(d, u) - origin.y - plane * shear.y) / f.lightTexel.y;
        // Between two planes a point may lie up to a texel beyond the planes' cross-sections.
        ASSERT_GE(gx, -1.5f) << i;
        ASSERT_LE(gx, float(f.lightWidth) + 0.5f) << i;
        ASSERT_GE(gy, -1.5f) << i;
        ASSERT_LE(gy, float(f.lightHeight) + 0.5f) << i;
    }
    // Light that is not refracted keeps its texel from plane to plane: the shear is the light's
    // lateral travel over one plane spacing.
    const glm::vec3 ld(f.lights[0].direction);
    const float step = f.planeSpacing / glm::dot(ld, w);
    EXPECT_NEAR(shear.x, glm::dot(ld, r) * step, 1e-5);
    EXPECT_NEAR(shear.y, glm::dot(ld, u) * step, 1e-5);
    EXPECT_EQ(f.planeCount, 17.0f);
    EXPECT_EQ(f.lightCount, 1u);
    EXPECT_NEAR(f.lights[0].direction.z, -std::sqrt(0.5), 1e-6);
}

TEST(FrameParams, CameraFrameLightIsTurnedIntoWorldSpace) {
    Scene s = twoObjectScene();
    s.camera.eye = {3, 0, 0};
    s.camera.target = {0, 0, 0};
    Light l;
    l.frame = LightFrame::Camera;
    l.direction = {0, 0, 1};  // straight ahead of the camera
    s.lights = {l};
    const gpu::FrameParams f = makeFrameParams(s);
    EXPECT_NEAR(f.lights[0].direction.x, -1.0, 1e-6);
    EXPECT_NEAR(f.lights[0].direction.y, 0.0, 1e-6);
}
