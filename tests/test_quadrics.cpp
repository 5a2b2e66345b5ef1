// Quadric construction and transforms against hand-computed values, through the scene language.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <caustica/dsl/parser.hpp>
#include <caustica/dsl/quadrics.hpp>

using namespace caustica;
using quadrics::evaluate;

namespace {

// The world quadric of the single shape of object "o" in a scene with the given object body.
Shape shapeOf(const std::string& body) {
    Scene s = parseScene("light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial m { }\nobject o { material m " + body +
                             " }\n",
                         "t.scene");
    return s.objects.at(0).root.shape;
}

// Entry (row, col) of the symmetric matrix.
double at(const Quadric& q, int row, int col) { return q.m[col][row]; }

void expectMatrix(const Quadric& q, const double (&expect)[4][4], double tol = 1e-12) {
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) EXPECT_NEAR(at(q, r, c), expect[r][c], tol) << "entry " << r << "," << c;
}

}  // namespace

TEST(Quadrics, UnitSphere) {
    Quadric q = quadrics::sphere({0, 0, 0}, 1);
    double e[4][4] = {{-1, 0, 0, 0}, {0, -1, 0, 0}, {0, 0, -1, 0}, {0, 0, 0, 1}};
    expectMatrix(q, e, 0);
    EXPECT_EQ(evaluate(q, {0, 0, 0}), 1.0);
    EXPECT_EQ(evaluate(q, {1, 0, 0}), 0.0);
    EXPECT_EQ(evaluate(q, {0, 2, 0}), -3.0);
}

TEST(Quadrics, TranslatedScaledSphereMatrix) {
    // sphere radius 1 at the origin, scale 2, then translate (1, 2, 3):
    // F = 1 - |x - t|^2 / 4 = -x.x/4 + (t/2).x + 1 - |t|^2/4, |t|^2 = 14.
    Shape s = shapeOf("sphere { center 0 0 0 radius 1 } scale 2 translate 1 2 3");
    double e[4][4] = {{-0.25, 0, 0, 0.25}, {0, -0.25, 0, 0.5}, {0, 0, -0.25, 0.75}, {0.25, 0.5, 0.75, 1 - 14.0 / 4}};
    expectMatrix(s.q, e);
    // The same sphere written directly.
    expectMatrix(shapeOf("sphere { center 1 2 3 radius 2 }").q, e);
    EXPECT_TRUE(s.bounded);
    EXPECT_NEAR(s.boxMin.x, -1, 1e-12);
    EXPECT_NEAR(s.boxMax.z, 5, 1e-12);
}

TEST(Quadrics, TransformOrderMatters) {
    // translate then scale moves the centre to (2, 0, 0); scale then translate to (1, 0, 0).
    Shape a = shapeOf("sphere { center 0 0 0 radius 1 } translate 1 0 0 scale 2");
    Shape b = shapeOf("sphere { center 0 0 0 radius 1 } scale 2 translate 1 0 0");
    EXPECT_NEAR(evaluate(a.q, {2, 0, 0}), 1.0, 1e-12);
    EXPECT_NEAR(evaluate(a.q, {4, 0, 0}), 0.0, 1e-12);
    EXPECT_NEAR(evaluate(b.q, {1, 0, 0}), 1.0, 1e-12);
    EXPECT_NEAR(evaluate(b.q, {3, 0, 0}), 0.0, 1e-12);
}

TEST(Quadrics, EllipsoidMatrix) {
    Shape s = shapeOf("ellipsoid { center 1 0 0 radii 2 4 0.5 }");
    // F = 1 - (x-1)^2/4 - y^2/16 - 4 z^2
    double e[4][4] = {{-0.25, 0, 0, 0.25}, {0, -1.0 / 16, 0, 0}, {0, 0, -4, 0}, {0.25, 0, 0, 0.75}};
    expectMatrix(s.q, e);
    EXPECT_TRUE(s.bounded);
    EXPECT_EQ(s.boxMin, glm::dvec3(-1, -4, -0.5));
    EXPECT_EQ(s.boxMax, glm::dvec3(3, 4, 0.5));
}

TEST(Quadrics, RotatedEllipsoidEvaluatesAtRotatedPoints) {
    // Long axis along x, rotated 90 degrees about z (right-handed): the long axis now lies along y.
    Shape s = shapeOf("ellipsoid { center 0 0 0 radii 2 1 1 } rotate 0 0 1 90");
    EXPECT_NEAR(evaluate(s.q, {0, 2, 0}), 0.0, 1e-12);
    EXPECT_NEAR(evaluate(s.q, {0, -2, 0}), 0.0, 1e-12);
    EXPECT_NEAR(evaluate(s.q, {1, 0, 0}), 0.0, 1e-12);
    EXPECT_NEAR(evaluate(s.q, {2, 0, 0}), -3.0, 1e-12);
    EXPECT_NEAR(evaluate(s.q, {0, 1, 0}), 0.75, 1e-12);
    EXPECT_NEAR(s.boxMin.x, -1, 1e-12);
    EXPECT_NEAR(s.boxMax.y, 2, 1e-12);
}

TEST(Quadrics, RotationIsRightHanded) {
    // A sphere at (1, 0, 0) rotated 90 degrees about +z goes to (0, 1, 0).
    Shape s = shapeOf("sphere { center 1 0 0 radius 0.5 } rotate 0 0 1 90");
    EXPECT_NEAR(evaluate(s.q, {0, 1, 0}), 1.0, 1e-12);
    // 45 degrees about y: (1, 0, 0) goes to (cos 45, 0, -sin 45).
    Shape t = shapeOf("sphere { center 1 0 0 radius 0.5 } rotate 0 2 0 45");
    double h = std::sqrt(0.5);
    EXPECT_NEAR(evaluate(t.q, {h, 0, -h}), 1.0, 1e-12);
    EXPECT_NEAR(t.boxMin.x, h - 0.5, 1e-12);
    EXPECT_NEAR(t.boxMax.z, -h + 0.5, 1e-12);
}

TEST(Quadrics, BoxOfARotatedEllipsoid) {
    // radii (2, 1, 1) rotated 45 degrees about z: half-extent along x and y is sqrt(4/2 + 1/2).
    Shape s = shapeOf("ellipsoid { center 0 0 0 radii 2 1 1 } rotate 0 0 1 45");
    double h = std::sqrt(2.5);
    EXPECT_NEAR(s.boxMax.x, h, 1e-12);
    EXPECT_NEAR(s.boxMin.y, -h, 1e-12);
    EXPECT_NEAR(s.boxMax.z, 1, 1e-12);
}

TEST(Quadrics, Cylinder) {
    Shape s = shapeOf("cylinder { center 1 0 0 axis 0 0 5 radius 2 }");
    // F = 1 - ((x-1)^2 + y^2)/4
    double e[4][4] = {{-0.25, 0, 0, 0.25}, {0, -0.25, 0, 0}, {0, 0, 0, 0}, {0.25, 0, 0, 0.75}};
    expectMatrix(s.q, e);
    EXPECT_FALSE(s.bounded);
    EXPECT_NEAR(evaluate(s.q, {1, 0, 1000}), 1.0, 1e-12);
}

TEST(Quadrics, DoubleCone) {
    // apex at origin, axis y, half-angle 45: F = y^2 - (x^2+y^2+z^2)/2 = (y^2 - x^2 - z^2)/2.
    Shape s = shapeOf("cone { apex 0 0 0 axis 0 1 0 angle 45 }");
    double e[4][4] = {{-0.5, 0, 0, 0}, {0, 0.5, 0, 0}, {0, 0, -0.5, 0}, {0, 0, 0, 0}};
    expectMatrix(s.q, e);
    EXPECT_GT(evaluate(s.q, {0, 1, 0}), 0.0);
    EXPECT_GT(evaluate(s.q, {0, -1, 0}), 0.0);  // both nappes are inside
    EXPECT_NEAR(evaluate(s.q, {1, 1, 0}), 0.0, 1e-12);
    EXPECT_LT(evaluate(s.q, {1, 0, 0}), 0.0);
}

TEST(Quadrics, ConeAngleIsTheHalfAngle) {
    // A narrow cone (half-angle 20 degrees): a point 19 degrees off the axis is inside, one 21
    // degrees off is outside, and the surface lies at 20 degrees, on both nappes.
    Shape s = shapeOf("cone { apex 0 0 0 axis 0 1 0 angle 20 }");
    auto at = [](double degrees, double r) {
        const double a = degrees * std::numbers::pi / 180.0;
        return glm::dvec3(r * std::sin(a), r * std::cos(a), 0.0);
    };
    EXPECT_GT(evaluate(s.q, at(19.0, 1.0)), 0.0);
    EXPECT_LT(evaluate(s.q, at(21.0, 1.0)), 0.0);
    EXPECT_NEAR(evaluate(s.q, at(20.0, 2.0)), 0.0, 1e-12);
    EXPECT_NEAR(evaluate(s.q, -at(20.0, 2.0)), 0.0, 1e-12);
    EXPECT_LT(evaluate(s.q, at(70.0, 1.0)), 0.0);
}

TEST(Quadrics, Paraboloid) {
    // vertex origin, axis y, focal 0.25: F = (4 * 0.25 * y - (x^2 + z^2)) / 1 = y - x^2 - z^2.
    Shape s = shapeOf("paraboloid { vertex 0 0 0 axis 0 1 0 focal 0.25 }");
    double e[4][4] = {{-1, 0, 0, 0}, {0, 0, 0, 0.5}, {0, 0, -1, 0}, {0, 0.5, 0, 0}};
    expectMatrix(s.q, e);
    // focal 1 at vertex (0, 1, 0): F = (4 (y - 1) - x^2 - z^2) / 16.
    Shape t = shapeOf("paraboloid { vertex 0 1 0 axis 0 2 0 focal 1 }");
    EXPECT_NEAR(evaluate(t.q, {2, 2, 0}), 0.0, 1e-12);
    EXPECT_NEAR(evaluate(t.q, {0, 5, 0}), 1.0, 1e-12);
}

TEST(Quadrics, PlaneInsideIsAwayFromTheNormal) {
    Shape s = shapeOf("plane { point 0 1 0 normal 0 2 0 }");
    // F = -(y - 1) = 1 - y
    double e[4][4] = {{0, 0, 0, 0}, {0, 0, 0, -0.5}, {0, 0, 0, 0}, {0, -0.5, 0, 1}};
    expectMatrix(s.q, e);
    EXPECT_GT(evaluate(s.q, {0, 0, 0}), 0.0);
    EXPECT_LT(evaluate(s.q, {0, 2, 0}), 0.0);
    EXPECT_FALSE(s.bounded);
}

TEST(Quadrics, GeneralQuadricHalvesTheCrossTerms) {
    Shape s = shapeOf("quadric { xx 1 yy 2 zz 3 xy 4 yz 6 xz 8 x 10 y 12 z 14 c 5 }");
    double e[4][4] = {{1, 2, 4, 5}, {2, 2, 3, 6}, {4, 3, 3, 7}, {5, 6, 7, 5}};
    expectMatrix(s.q, e, 0);
    glm::dvec3 p(0.5, -1, 2);
    double f = 1 * 0.25 + 2 * 1 + 3 * 4 + 4 * (0.5 * -1) + 6 * (-1 * 2) + 8 * (0.5 * 2) + 10 * 0.5 + 12 * -1 + 14 * 2 + 5;
    EXPECT_NEAR(evaluate(s.q, p), f, 1e-12);
    EXPECT_EQ(s.kind, ShapeKind::General);
    EXPECT_FALSE(s.bounded);
}

TEST(Quadrics, PerturbationsShareTheTransformAndEnlargeTheBox) {
    Shape s = shapeOf("sphere { center 0 0 0 radius 1\n"
                      "  perturb 0.5 sphere { center 1 0 0 radius 1 }\n"
                      "  perturb -0.5 sphere { center 0 0 -3 radius 1 } }\n"
                      "translate 0 1 0");
    ASSERT_EQ(s.perturbations.size(), 2u);
    EXPECT_EQ(s.perturbations[0].factor, 0.5);
    EXPECT_EQ(s.perturbations[0].kind, ShapeKind::Sphere);
    EXPECT_EQ(s.perturbations[1].factor, -0.5);
    // The first perturbation is centred at (1, 1, 0) in the world.
    EXPECT_NEAR(evaluate(s.perturbations[0].q, {1, 1, 0}), 1.0, 1e-12);
    EXPECT_NEAR(evaluate(s.perturbations[1].q, {0, 1, -3}), 1.0, 1e-12);
    EXPECT_EQ(s.perturbations[0].loc.line, 4);
    // Box: the base [-1,1]x[0,2]x[-1,1] united with the positive one [0,2]x[0,2]x[-1,1]; the negative one adds nothing.
    EXPECT_TRUE(s.bounded);
    EXPECT_NEAR(s.boxMin.x, -1, 1e-12);
    EXPECT_NEAR(s.boxMax.x, 2, 1e-12);
    EXPECT_NEAR(s.boxMin.y, 0, 1e-12);
    EXPECT_NEAR(s.boxMax.y, 2, 1e-12);
    EXPECT_NEAR(s.boxMin.z, -1, 1e-12);
    EXPECT_NEAR(s.boxMax.z, 1, 1e-12);
}

TEST(Quadrics, PositiveUnboundedPerturbationMakesTheShapeUnbounded) {
    EXPECT_FALSE(shapeOf("sphere { center 0 0 0 radius 1 perturb 0.1 plane { point 0 0 0 normal 0 1 0 } }").bounded);
    EXPECT_TRUE(shapeOf("sphere { center 0 0 0 radius 1 perturb -0.1 plane { point 0 0 0 normal 0 1 0 } }").bounded);
    EXPECT_FALSE(shapeOf("ellipsoid { center 0 0 0 radii 1 1 1 perturb 0.1 quadric { xx -1 yy -1 zz -1 c 1 } }").bounded);
}

TEST(Quadrics, TransformsInsideTreesAndShapesApplyFirst) {
    Scene s = parseScene("light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial m { }\n"
                         "object o { material m union { sphere { center 0 0 0 radius 1 translate 1 0 0 } scale 2 }\n"
                         "  translate 0 0 5 }\n",
                         "t.scene");
    const Shape& sh = s.objects[0].root.children.at(0).shape;
    // translate (1,0,0), then scale 2, then translate (0,0,5): centre (2, 0, 5), radius 2.
    EXPECT_NEAR(evaluate(sh.q, {2, 0, 5}), 1.0, 1e-12);
    EXPECT_NEAR(evaluate(sh.q, {4, 0, 5}), 0.0, 1e-12);
}

TEST(Quadrics, TransformedMatchesInverseFormula) {
    quadrics::Transform t;
    t.scale({1, 2, 3});
    t.rotate({1, 1, 0}, 33);
    t.translate({0.5, -1, 2});
    glm::dmat4 product = t.forward * t.inverse;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) EXPECT_NEAR(product[i][j], i == j ? 1.0 : 0.0, 1e-12);
    Quadric q = quadrics::transformed(quadrics::sphere({0, 0, 0}, 1), t.inverse);
    // Points on the unit sphere map to points on the surface.
    for (glm::dvec3 p : {glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0, 0, -1), glm::normalize(glm::dvec3(1, 2, 3))}) {
        glm::dvec3 w = glm::dvec3(t.forward * glm::dvec4(p, 1.0));
        EXPECT_NEAR(evaluate(q, w), 0.0, 1e-12);
    }
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) EXPECT_EQ(q.m[i][j], q.m[j][i]);
}

TEST(Quadrics, Gradient) {
    Quadric q = quadrics::sphere({0, 0, 0}, 2);  // F = 1 - |x|^2/4, grad = -x/2
    glm::dvec3 g = quadrics::gradient(q, {1, 2, 3});
    EXPECT_NEAR(g.x, -0.5, 1e-15);
    EXPECT_NEAR(g.y, -1.0, 1e-15);
    EXPECT_NEAR(g.z, -1.5, 1e-15);
}
