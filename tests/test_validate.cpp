// Stage 3 of the scene language: validation errors with exact locations, and the scene model.
#include <gtest/gtest.h>

#include <cmath>

#include <caustica/dsl/parser.hpp>

using namespace caustica;

namespace {

using Lines = std::vector<std::string>;

Lines diagnostics(const std::string& text) {
    Lines out;
    for (auto& d : parseSceneText(text, "t.scene").diagnostics) out.push_back(d.str());
    return out;
}

// Lines 1 and 2 of most test scenes; line 3 is the object, whose body starts at column 23.
const std::string kHead = "light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial m { }\n";
std::string object(const std::string& body) { return kHead + "object o { material m " + body + " }\n"; }
const std::string kSphere = "sphere { center 0 0 0 radius 1 }";

}  // namespace

TEST(Validate, MinimalSceneIsValid) {
    EXPECT_EQ(diagnostics(object(kSphere)), Lines{});
}

TEST(Validate, UnknownKeywordSuggestsTheClosest) {
    EXPECT_EQ(diagnostics(object("sphere { center 0 0 0 radus 1 }")),
              (Lines{"t.scene:3:23: error: 'sphere' is missing 'radius'",
                     "t.scene:3:45: error: unknown keyword 'radus' in 'sphere'; did you mean 'radius'?"}));
    EXPECT_EQ(diagnostics("rendr { width 10 }\n" + object(kSphere)),
              Lines{"t.scene:1:1: error: unknown keyword 'rendr' at the top level; did you mean 'render'?"});
    EXPECT_EQ(diagnostics(object("sphere { center 0 0 0 radius 1 } spin 0 1 0 3")),
              Lines{"t.scene:3:56: error: unknown keyword 'spin' in 'object'"});
}

TEST(Validate, MissingParameterIsNamed) {
    EXPECT_EQ(diagnostics("bounds { min 0 0 0 }\n" + object(kSphere)),
              Lines{"t.scene:1:1: error: 'bounds' is missing 'max'"});
    EXPECT_EQ(diagnostics("light { irradiance 1 1 1 }\nmaterial m { }\nobject o { material m " + kSphere + " }\n"),
              Lines{"t.scene:1:1: error: 'light' is missing 'direction'"});
    EXPECT_EQ(diagnostics(kHead + "object o { " + kSphere + " }\n"),
              (Lines{"t.scene:2:1: warning: material 'm' is not used",
                     "t.scene:3:1: error: object 'o' is missing 'material'"}));
}

TEST(Validate, DuplicateParameter) {
    EXPECT_EQ(diagnostics(object("sphere { center 0 0 0 radius 1 radius 2 }")),
              Lines{"t.scene:3:54: error: duplicate parameter 'radius' (first given at 3:45)"});
}

TEST(Validate, DuplicateStatement) {
    EXPECT_EQ(diagnostics("render { width 10 }\nrender { height 10 }\n" + object(kSphere)),
              Lines{"t.scene:2:1: error: duplicate 'render' statement (first at 1:1)"});
}

TEST(Validate, WrongCountOfNumbers) {
    EXPECT_EQ(diagnostics(object("sphere { center 0 0 radius 1 }")),
              Lines{"t.scene:3:32: error: 'center' takes 3 numbers, got 2"});
    EXPECT_EQ(diagnostics(object(kSphere + " scale 1 2")),
              Lines{"t.scene:3:56: error: 'scale' takes 1 or 3 numbers, got 2"});
    EXPECT_EQ(diagnostics("camera { eye 0 0 5 target 0 0 0 fov 40 50 }\n" + object(kSphere)),
              Lines{"t.scene:1:33: error: 'fov' takes 1 number, got 2"});
    EXPECT_EQ(diagnostics(object(kSphere + " rotate 0 1 0")),
              Lines{"t.scene:3:56: error: 'rotate' takes 4 numbers, got 3"});
}

TEST(Validate, NegativeOrZeroRadius) {
    EXPECT_EQ(diagnostics(object("sphere { center 0 0 0 radius -1 }")),
              Lines{"t.scene:3:52: error: 'radius' must be positive, got -1"});
    EXPECT_EQ(diagnostics(object("ellipsoid { center 0 0 0 radii 1 0 2 }")),
              Lines{"t.scene:3:56: error: 'radii' must be positive, got 0"});
    EXPECT_EQ(diagnostics(object("cylinder { center 0 0 0 axis 0 1 0 radius 0 }")),
              Lines{"t.scene:3:65: error: 'radius' must be positive, got 0"});
}

TEST(Validate, ZeroLengthNormalOrAxis) {
    EXPECT_EQ(diagnostics(object("plane { point 0 0 0 normal 0 0 0 }")),
              Lines{"t.scene:3:43: error: 'normal' must not be zero-length"});
    EXPECT_EQ(diagnostics(object("cylinder { center 0 0 0 axis 0 0 0 radius 1 }")),
              Lines{"t.scene:3:47: error: 'axis' must not be zero-length"});
    EXPECT_EQ(diagnostics("light { direction 0 0 0 irradiance 1 1 1 }\nmaterial m { }\nobject o { material m " +
                          kSphere + " }\n"),
              Lines{"t.scene:1:9: error: 'direction' must not be zero-length"});
}

TEST(Validate, ShapeValueRanges) {
    EXPECT_EQ(diagnostics(object("cone { apex 0 0 0 axis 0 1 0 angle 90 }")),
              Lines{"t.scene:3:58: error: 'angle' must be in (0, 90) degrees, got 90"});
    EXPECT_EQ(diagnostics(object("paraboloid { vertex 0 0 0 axis 0 1 0 focal -0.5 }")),
              Lines{"t.scene:3:66: error: 'focal' must be positive, got -0.5"});
    EXPECT_EQ(diagnostics(object("quadric { c 1 }")),
              Lines{"t.scene:3:23: error: 'quadric' is constant: give at least one of xx yy zz xy yz xz x y z"});
}

TEST(Validate, FovOutsideOpenInterval) {
    EXPECT_EQ(diagnostics("camera { eye 0 0 5 target 0 0 0 fov 180 }\n" + object(kSphere)),
              Lines{"t.scene:1:37: error: 'fov' must be in (0, 180) degrees, got 180"});
    EXPECT_EQ(diagnostics("camera { eye 0 0 5 target 0 0 0 fov 0 }\n" + object(kSphere)),
              Lines{"t.scene:1:37: error: 'fov' must be in (0, 180) degrees, got 0"});
}

TEST(Validate, MaterialValueRanges) {
    auto scene = [](const std::string& params) {
        return "light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial m { " + params + " }\nobject o { material m " +
               kSphere + " }\n";
    };
    EXPECT_EQ(diagnostics(scene("ior 0")), Lines{"t.scene:2:18: error: 'ior' must be positive, got 0"});
    EXPECT_EQ(diagnostics(scene("ior 1.5 absorption 0 -1 0")),
              Lines{"t.scene:2:35: error: 'absorption' must not be negative, got -1"});
    EXPECT_EQ(diagnostics(scene("roughness 0")), Lines{"t.scene:2:24: error: 'roughness' must be in (0, 1], got 0"});
    EXPECT_EQ(diagnostics(scene("roughness 1.5")),
              Lines{"t.scene:2:24: error: 'roughness' must be in (0, 1], got 1.5"});
    EXPECT_EQ(diagnostics(scene("schlick 2")), Lines{"t.scene:2:22: error: 'schlick' must be in [0, 1], got 2"});
    EXPECT_EQ(diagnostics(scene("albedo 0.5 1.2 0.5")),
              Lines{"t.scene:2:25: error: 'albedo' must be in [0, 1], got 1.2"});
}

TEST(Validate, ParametersUnusedByTheMaterialKind) {
    auto scene = [](const std::string& params) {
        return "light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial m { " + params + " }\nobject o { material m " +
               kSphere + " }\n";
    };
    EXPECT_EQ(diagnostics(scene("ior 1.5 albedo 1 1 1")),
              Lines{"t.scene:2:22: error: parameter 'albedo' is not used by a transparent material (one with 'ior')"});
    EXPECT_EQ(diagnostics(scene("ior 1.5 schlick 1")),
              Lines{"t.scene:2:22: error: parameter 'schlick' is not used by a transparent material (one with 'ior')"});
    EXPECT_EQ(diagnostics(scene("absorption 1 1 1")),
              Lines{"t.scene:2:14: error: parameter 'absorption' is not used by an opaque material (one without 'ior')"});
}

TEST(Validate, RenderLimits) {
    EXPECT_EQ(diagnostics("render { width 0 }\n" + object(kSphere)),
              Lines{"t.scene:1:16: error: 'width' must be a whole number from 1 to 8192, got 0"});
    EXPECT_EQ(diagnostics("render { height 9000 }\n" + object(kSphere)),
              Lines{"t.scene:1:17: error: 'height' must be a whole number from 1 to 8192, got 9000"});
    EXPECT_EQ(diagnostics("render { width 640.5 }\n" + object(kSphere)),
              Lines{"t.scene:1:16: error: 'width' must be a whole number from 1 to 8192, got 640.5"});
    EXPECT_EQ(diagnostics("render { slices -3 }\n" + object(kSphere)),
              Lines{"t.scene:1:17: error: 'slices' must be a whole number from 1 to 8192, got -3"});
    EXPECT_EQ(diagnostics("render { slices 8193 }\n" + object(kSphere)),
              Lines{"t.scene:1:17: error: 'slices' must be a whole number from 1 to 8192, got 8193"});
    EXPECT_EQ(diagnostics("render { filter 9 }\n" + object(kSphere)),
              Lines{"t.scene:1:17: error: 'filter' must be in [0, 8], got 9"});
    EXPECT_EQ(diagnostics("render { light_scale 0 }\n" + object(kSphere)),
              Lines{"t.scene:1:22: error: 'light_scale' must be in (0, 4], got 0"});
    EXPECT_EQ(diagnostics("render { max_gain -1 }\n" + object(kSphere)),
              Lines{"t.scene:1:19: error: 'max_gain' must be in (0, 1000000], got -1"});
}

TEST(Validate, TooManyLights) {
    std::string text;
    for (int i = 0; i < 9; ++i) text += "light { direction 0 -1 -1 irradiance 1 1 1 }\n";
    text += "material m { }\nobject o { material m " + kSphere + " }\n";
    EXPECT_EQ(diagnostics(text), Lines{"t.scene:9:1: error: too many lights: at most 8 are supported"});
}

TEST(Validate, NoLight) {
    EXPECT_EQ(diagnostics("material m { }\nobject o { material m " + kSphere + " }\n"),
              Lines{"t.scene: error: scene has no light"});
}

TEST(Validate, BoundsMinBelowMax) {
    EXPECT_EQ(diagnostics("bounds { min -1 0 -1 max 1 0 1 }\n" + object(kSphere)),
              Lines{"t.scene:1:22: error: bounds 'min' must be less than 'max' on every axis (y: 0 >= 0)"});
}

TEST(Validate, ZeroScaleAndRotationAxis) {
    EXPECT_EQ(diagnostics(object(kSphere + " scale 1 0 1")),
              Lines{"t.scene:3:64: error: 'scale' must not be zero, got 0"});
    EXPECT_EQ(diagnostics(object(kSphere + " scale 0")), Lines{"t.scene:3:62: error: 'scale' must not be zero, got 0"});
    EXPECT_EQ(diagnostics(object(kSphere + " rotate 0 0 0 30")),
              Lines{"t.scene:3:56: error: 'rotate' axis must not be zero-length"});
}

TEST(Validate, ExtremeTransformIsNotFinite) {
    EXPECT_EQ(diagnostics(object(kSphere + " scale 1e-300")),
              Lines{"t.scene:3:23: error: 'sphere' is out of range after its transforms (a coefficient beyond 1e30: values too large or too small)"});
}

TEST(Validate, CameraEyeEqualsTarget) {
    EXPECT_EQ(diagnostics("camera { eye 1 2 3 target 1 2 3 }\n" + object(kSphere)),
              Lines{"t.scene:1:20: error: camera 'eye' and 'target' are the same point"});
}

TEST(Validate, CameraUpParallelToView) {
    EXPECT_EQ(diagnostics("camera { eye 0 5 0 target 0 0 0 up 0 1 0 }\n" + object(kSphere)),
              Lines{"t.scene:1:33: error: camera 'up' is parallel to the view direction"});
    EXPECT_EQ(diagnostics("camera { eye 0 5 0 target 0 0 0 up 0 0 0 }\n" + object(kSphere)),
              Lines{"t.scene:1:33: error: 'up' must not be zero-length"});
}

TEST(Validate, UndefinedMaterial) {
    EXPECT_EQ(diagnostics("light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial glass { ior 1.5 }\n"
                          "object o { material glas " + kSphere + " }\n"),
              (Lines{"t.scene:2:1: warning: material 'glass' is not used",
                     "t.scene:3:21: error: undefined material 'glas'; did you mean 'glass'?"}));
}

TEST(Validate, UnusedMaterialIsAWarningOnly) {
    LoadResult r = parseSceneText(object(kSphere) + "material spare { albedo 0.1 0.2 0.3 }\n", "t.scene");
    EXPECT_TRUE(r.ok());
    ASSERT_EQ(r.diagnostics.size(), 1u);
    EXPECT_EQ(r.diagnostics[0].str(), "t.scene:4:1: warning: material 'spare' is not used");
}

TEST(Validate, LightTowardsTheCamera) {
    // The camera looks along -z; this light travels along +y+z, back towards it.
    EXPECT_EQ(diagnostics("camera { eye 0 0 5 target 0 0 0 }\nlight { direction 0 0.8 0.6 irradiance 1 1 1 }\n"
                          "material m { }\nobject o { material m " + kSphere + " }\n"),
              Lines{"t.scene:2:9: error: light travels towards the camera (dot(direction, forward) = -0.6); the plane "
                    "sweep needs light from the viewer's hemisphere"});
}

TEST(Validate, LightPerpendicularToTheView) {
    EXPECT_EQ(diagnostics("camera { eye 0 0 5 target 0 0 0 }\nlight { direction 1 0 0 irradiance 1 1 1 }\n"
                          "material m { }\nobject o { material m " + kSphere + " }\n"),
              Lines{"t.scene:2:9: error: light travels across the view direction (dot(direction, forward) = 0); the "
                    "plane sweep needs light from the viewer's hemisphere"});
}

TEST(Validate, CameraFrameLightIsCheckedInWorldSpace) {
    // In the camera frame z is forward: 0 0 -1 travels straight back at the viewer.
    EXPECT_EQ(diagnostics("camera { eye 0 0 5 target 0 0 0 }\nlight { direction 0 0 -1 frame camera irradiance 1 1 1 }\n"
                          "material m { }\nobject o { material m " + kSphere + " }\n"),
              Lines{"t.scene:2:9: error: light travels towards the camera (dot(direction, forward) = -1); the plane "
                    "sweep needs light from the viewer's hemisphere"});
    // The same direction in the world frame travels along the view.
    EXPECT_EQ(diagnostics("camera { eye 0 0 5 target 0 0 0 }\nlight { direction 0 0 -1 frame world irradiance 1 1 1 }\n"
                          "material m { }\nobject o { material m " + kSphere + " }\n"),
              Lines{});
    // Camera frame: x is right, so for a camera looking along -z from +z, world +x; that is perpendicular.
    EXPECT_EQ(diagnostics("camera { eye 0 0 5 target 0 0 0 }\nlight { direction 1 0 0 frame camera irradiance 1 1 1 }\n"
                          "material m { }\nobject o { material m " + kSphere + " }\n")
                  .size(),
              1u);
}

TEST(Validate, BadLightFrame) {
    EXPECT_EQ(diagnostics("light { direction 0 -1 -1 irradiance 1 1 1 frame camra }\nmaterial m { }\nobject o { material m " +
                          kSphere + " }\n"),
              Lines{"t.scene:1:50: error: 'frame' must be 'camera' or 'world', got 'camra'; did you mean 'camera'?"});
}

TEST(Validate, NegativeIrradianceAndRadiance) {
    EXPECT_EQ(diagnostics("light { direction 0 -1 -1 irradiance 1 -1 1 }\nmaterial m { }\nobject o { material m " +
                          kSphere + " }\n"),
              Lines{"t.scene:1:40: error: 'irradiance' must not be negative, got -1"});
    EXPECT_EQ(diagnostics("environment { radiance -0.1 0 0 }\n" + object(kSphere)),
              Lines{"t.scene:1:24: error: 'radiance' must not be negative, got -0.1"});
}

TEST(Validate, ObjectWithoutShape) {
    EXPECT_EQ(diagnostics(object("translate 1 0 0")), Lines{"t.scene:3:1: error: object 'o' has no shape"});
}

TEST(Validate, TwoShapesWithoutATree) {
    EXPECT_EQ(diagnostics(object(kSphere + " plane { point 0 0 0 normal 0 1 0 }")),
              Lines{"t.scene:3:56: error: object 'o' has more than one shape; combine them with union, intersect or "
                    "subtract"});
}

TEST(Validate, DuplicateNames) {
    EXPECT_EQ(diagnostics(object(kSphere) + "object o { material m " + kSphere + " }\n"),
              Lines{"t.scene:4:8: error: duplicate object 'o' (first defined at 3:1)"});
    EXPECT_EQ(diagnostics(object(kSphere) + "material m { }\n"),
              Lines{"t.scene:4:10: error: duplicate material 'm' (first defined at 2:1)"});
}

TEST(Validate, StatementFormErrors) {
    EXPECT_EQ(diagnostics("render\n" + object(kSphere)), Lines{"t.scene:1:1: error: 'render' needs a block '{ ... }'"});
    EXPECT_EQ(diagnostics("render 3 { }\n" + object(kSphere)),
              Lines{"t.scene:1:8: error: unexpected number '3' after 'render'"});
    EXPECT_EQ(diagnostics(object(kSphere) + "material { }\n"), Lines{"t.scene:4:1: error: 'material' needs a name"});
    EXPECT_EQ(diagnostics(object("sphere { center 0 0 0 radius 1 { } }")),
              Lines{"t.scene:3:54: error: 'radius' does not take a block"});
}

TEST(Validate, TreeErrors) {
    EXPECT_EQ(diagnostics(object("union { }")), Lines{"t.scene:3:23: error: 'union' has no shapes"});
    EXPECT_EQ(diagnostics(object("subtract { " + kSphere + " }")),
              Lines{"t.scene:3:23: error: 'subtract' needs at least two parts: what to keep, then what to cut away"});
    EXPECT_EQ(diagnostics(object("intersect { " + kSphere + " sphere { center 0 0 0 radius -2 } }")),
              Lines{"t.scene:3:97: error: 'radius' must be positive, got -2"});
}

TEST(Validate, SeveralErrorsAreAllReportedInFileOrder) {
    EXPECT_EQ(diagnostics("render { width 0 height -1 }\n"
                          "camera { eye 0 0 5 target 0 0 0 fov 200 }\n"
                          "light { direction 0 -1 -1 irradiance 1 1 1 }\n"
                          "material m { ior -1 }\n"
                          "object o { material n sphere { center 0 0 0 radius 0 } }\n"),
              (Lines{"t.scene:1:16: error: 'width' must be a whole number from 1 to 8192, got 0",
                     "t.scene:1:25: error: 'height' must be a whole number from 1 to 8192, got -1",
                     "t.scene:2:37: error: 'fov' must be in (0, 180) degrees, got 200",
                     "t.scene:4:1: warning: material 'm' is not used",
                     "t.scene:4:18: error: 'ior' must be positive, got -1",
                     "t.scene:5:21: error: undefined material 'n'",
                     "t.scene:5:52: error: 'radius' must be positive, got 0"}));
}

// ---- the model -------------------------------------------------------------------------------

TEST(Model, FieldsAreFilled) {
    Scene s = parseScene("render { width 320 height 200 slices 64 filter 2 light_scale 0.5 max_gain 8 }\n"
                         "camera { eye 0 1 4 target 0 1 0 up 0 2 0 fov 30 }\n"
                         "light { direction 0 -3 -4 irradiance 1 2 3 }\n"
                         "light { direction 0 0 2 frame camera irradiance 4 5 6 }\n"
                         "environment { radiance 0.1 0.2 0.3 }\n"
                         "bounds { min -1 -2 -3 max 1 2 3 }\n"
                         "material glass { ior 1.5 absorption 0.1 0.2 0.3 roughness 0.05 }\n"
                         "material floor { albedo 0.7 0.6 0.5 schlick 0.25 }\n"
                         "object a { material floor plane { point 0 0 0 normal 0 1 0 } }\n"
                         "object b { material glass sphere { center 0 1 0 radius 0.5 } }\n",
                         "dir/my-scene.scene");
    EXPECT_EQ(s.name, "my-scene");
    EXPECT_EQ(s.render.width, 320);
    EXPECT_EQ(s.render.height, 200);
    EXPECT_EQ(s.render.slices, 64);
    EXPECT_EQ(s.render.filter, 2.0);
    EXPECT_EQ(s.render.lightScale, 0.5);
    EXPECT_EQ(s.render.maxGain, 8.0);
    EXPECT_EQ(s.camera.eye, glm::dvec3(0, 1, 4));
    EXPECT_EQ(s.camera.target, glm::dvec3(0, 1, 0));
    EXPECT_EQ(s.camera.up, glm::dvec3(0, 1, 0));  // normalised
    EXPECT_EQ(s.camera.fov, 30.0);
    ASSERT_EQ(s.lights.size(), 2u);
    EXPECT_NEAR(s.lights[0].direction.y, -0.6, 1e-15);
    EXPECT_NEAR(s.lights[0].direction.z, -0.8, 1e-15);
    EXPECT_EQ(s.lights[0].frame, LightFrame::World);
    EXPECT_EQ(s.lights[0].irradiance, glm::dvec3(1, 2, 3));
    EXPECT_EQ(s.lights[1].direction, glm::dvec3(0, 0, 1));  // kept in the camera frame
    EXPECT_EQ(s.lights[1].frame, LightFrame::Camera);
    EXPECT_EQ(s.environment, glm::dvec3(0.1, 0.2, 0.3));
    EXPECT_TRUE(s.bounds.given);
    EXPECT_EQ(s.bounds.min, glm::dvec3(-1, -2, -3));
    EXPECT_EQ(s.bounds.max, glm::dvec3(1, 2, 3));
    ASSERT_EQ(s.materials.size(), 2u);
    EXPECT_EQ(s.materials[0].name, "glass");
    EXPECT_TRUE(s.materials[0].transparent);
    EXPECT_EQ(s.materials[0].ior, 1.5);
    EXPECT_EQ(s.materials[0].absorption, glm::dvec3(0.1, 0.2, 0.3));
    EXPECT_EQ(s.materials[0].roughness, 0.05);
    EXPECT_FALSE(s.materials[1].transparent);
    EXPECT_EQ(s.materials[1].albedo, glm::dvec3(0.7, 0.6, 0.5));
    EXPECT_EQ(s.materials[1].schlick, 0.25);
    EXPECT_EQ(s.materials[1].roughness, 0.3);  // default
    ASSERT_EQ(s.objects.size(), 2u);
    EXPECT_EQ(s.objects[0].name, "a");  // declaration order is kept: later objects win
    EXPECT_EQ(s.objects[0].material, 1);
    EXPECT_EQ(s.objects[1].material, 0);
    EXPECT_EQ(s.objects[1].root.op, NodeOp::Shape);
    EXPECT_EQ(s.objects[1].root.shape.kind, ShapeKind::Sphere);
    EXPECT_EQ(s.objects[1].loc.line, 10);
}

TEST(Model, DefaultsWhenStatementsAreAbsent) {
    Scene s = parseScene(object(kSphere), "t.scene");
    RenderSettings r;
    EXPECT_EQ(s.render.width, r.width);
    EXPECT_EQ(s.render.slices, r.slices);
    EXPECT_FALSE(s.bounds.given);
    EXPECT_EQ(s.bounds.min, glm::dvec3(-2));
    EXPECT_EQ(s.bounds.max, glm::dvec3(2));
    EXPECT_EQ(s.environment, glm::dvec3(0));
    EXPECT_EQ(s.camera.fov, 40.0);
    Material m = s.materials[0];
    EXPECT_FALSE(m.transparent);
    EXPECT_EQ(m.albedo, glm::dvec3(0.8));
}

TEST(Model, TreesKeepTheirOrder) {
    Scene s = parseScene(object("subtract { " + kSphere +
                                " union { plane { point 0 0 0 normal 0 1 0 } cylinder { center 0 0 0 axis 0 1 0 radius 0.5 } } }"),
                         "t.scene");
    const Node& root = s.objects[0].root;
    EXPECT_EQ(root.op, NodeOp::Subtract);
    ASSERT_EQ(root.children.size(), 2u);
    EXPECT_EQ(root.children[0].shape.kind, ShapeKind::Sphere);
    EXPECT_EQ(root.children[1].op, NodeOp::Union);
    ASSERT_EQ(root.children[1].children.size(), 2u);
    EXPECT_EQ(root.children[1].children[0].shape.kind, ShapeKind::Plane);
    EXPECT_EQ(root.children[1].children[1].shape.kind, ShapeKind::Cylinder);
}

TEST(Model, SceneErrorCarriesTheDiagnostics) {
    try {
        parseScene(object("sphere { center 0 0 0 radius -1 }"), "t.scene");
        FAIL() << "no exception";
    } catch (const SceneError& e) {
        EXPECT_STREQ(e.what(), "t.scene:3:52: error: 'radius' must be positive, got -1");
        ASSERT_EQ(e.diagnostics().size(), 1u);
        EXPECT_EQ(e.diagnostics()[0].loc.line, 3);
    }
}

TEST(Model, HugeDirectionComponentsNormaliseWithoutOverflow) {
    Scene s = parseScene("light { direction 0 -1e30 -1e30 irradiance 1 1 1 }\nmaterial m { }\n"
                         "object o { material m sphere { center 0 0 0 radius 1 } rotate 1e30 0 0 90 }\n",
                         "t.scene");
    EXPECT_NEAR(s.lights[0].direction.y, -std::sqrt(0.5), 1e-15);
    EXPECT_NEAR(s.lights[0].direction.z, -std::sqrt(0.5), 1e-15);
}

TEST(Validate, HugeValuesAreErrorsNotInfinities) {
    EXPECT_EQ(diagnostics(object("sphere { center 1e300 0 0 radius 1 }")),
              Lines{"t.scene:3:39: error: 'center' is too large (magnitude at most 1e30), got 1e300"});
    EXPECT_EQ(diagnostics(object("sphere { center 0 0 0 radius 1e-30 }")),
              Lines{"t.scene:3:23: error: 'sphere' is out of range after its transforms (a coefficient beyond 1e30: values too large or too small)"});
    EXPECT_EQ(diagnostics("bounds { min -1e308 -1 -1 max 1 1 1 }\n" + object(kSphere)),
              Lines{"t.scene:1:14: error: 'min' is too large (magnitude at most 1e30), got -1e308"});
    EXPECT_EQ(diagnostics(object("sphere { center 0 0 0 radius 1 perturb 1e31 sphere { center 0 0 0 radius 1 } }")),
              Lines{"t.scene:3:62: error: 'perturb' factor is too large (magnitude at most 1e30), got 1e31"});
    EXPECT_EQ(diagnostics(object("ellipsoid { center 0 0 0 radii 1e20 1 1 } scale 1e20")),
              Lines{"t.scene:3:23: error: 'ellipsoid' is out of range after its transforms (a coefficient beyond 1e30: values too large or too small)"});
}

TEST(Validate, ObjectWithoutNameIsNamedPlainly) {
    EXPECT_EQ(diagnostics(kHead + "object { }\n"),
              (Lines{"t.scene:2:1: warning: material 'm' is not used", "t.scene:3:1: error: 'object' needs a name",
                     "t.scene:3:1: error: object is missing 'material'", "t.scene:3:1: error: object has no shape"}));
}

TEST(Validate, NonFiniteNumbersAreErrorsWhereWritten) {
    EXPECT_EQ(diagnostics(object("sphere { center 0 nan 0 radius 1 }")),
              Lines{"t.scene:3:41: error: 'center' takes finite numbers only, got nan"});
    EXPECT_EQ(diagnostics(object("sphere { center 0 0 0 radius -inf }")),
              Lines{"t.scene:3:52: error: 'radius' takes finite numbers only, got -inf"});
    EXPECT_EQ(diagnostics(object("sphere { center 0 0 0 radius Infinity }")),
              Lines{"t.scene:3:52: error: 'radius' takes finite numbers only, got Infinity"});
    EXPECT_EQ(diagnostics(object("sphere { center 0 0 0 radius 1 perturb NaN sphere { center 0 0 0 radius 1 } }")),
              Lines{"t.scene:3:62: error: 'perturb' factor must be a finite number, got NaN"});
    EXPECT_EQ(diagnostics("render { width +inf }\n" + object(kSphere)),
              Lines{"t.scene:1:16: error: 'width' takes finite numbers only, got +inf"});
    // A name may still be spelt so.
    EXPECT_EQ(diagnostics("light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial nan { }\nobject inf { material nan " +
                          kSphere + " }\n"),
              Lines{});
}

namespace {

// Line 1: bounds from -1 to 1; line 4: the object (column 1).
Lines outsideDiagnostics(const std::string& body) {
    return diagnostics("bounds { min -1 -1 -1 max 1 1 1 }\n" + object(body));
}
const Lines kOutside = {"t.scene:4:1: warning: object 'o' lies entirely outside the scene's bounds (min -1 -1 -1 max "
                        "1 1 1): it is not drawn"};

}  // namespace

TEST(Validate, ObjectOutsideTheBoundsIsAWarning) {
    EXPECT_EQ(outsideDiagnostics("sphere { center 5 0 0 radius 1 }"), kOutside);
    EXPECT_EQ(outsideDiagnostics("sphere { center 0 0 0 radius 0.5 } translate 0 3 0"), kOutside);
    EXPECT_EQ(outsideDiagnostics("plane { point 0 -2 0 normal 0 1 0 }"), kOutside);  // inside: y < -2
    EXPECT_EQ(outsideDiagnostics("union { sphere { center 5 0 0 radius 1 } sphere { center -5 0 0 radius 1 } }"),
              kOutside);
    EXPECT_EQ(outsideDiagnostics("intersect { sphere { center 0 0 0 radius 0.5 } plane { point 0 -2 0 normal 0 1 0 } }"),
              kOutside);
    EXPECT_EQ(outsideDiagnostics("intersect { cylinder { center 5 0 0 axis 0 1 0 radius 1 } sphere { center 5 0 0 "
                                 "radius 2 } }"),
              kOutside);
    EXPECT_EQ(outsideDiagnostics("subtract { sphere { center 0 4 0 radius 1 } sphere { center 0 0 0 radius 1 } }"),
              kOutside);
    EXPECT_EQ(outsideDiagnostics("intersect { sphere { center 0.5 0 0 radius 1 } sphere { center 3 0 0 radius 1 } }"),
              kOutside);
    // A warning only: the scene is still valid.
    EXPECT_TRUE(parseSceneText("bounds { min -1 -1 -1 max 1 1 1 }\n" + object("sphere { center 5 0 0 radius 1 }"),
                               "t.scene")
                    .ok());
    // Without a bounds statement, the default bounds.
    EXPECT_EQ(diagnostics(object("sphere { center 0 9 0 radius 1 }")),
              Lines{"t.scene:3:1: warning: object 'o' lies entirely outside the scene's bounds (not given, so min -2 "
                    "-2 -2 max 2 2 2): it is not drawn"});
}

TEST(Validate, ObjectReachingIntoTheBoundsIsNotWarnedOf) {
    for (const char* body : {"sphere { center 0 0 0 radius 1 }", "sphere { center 1.5 0 0 radius 1 }",
                             "sphere { center 2 0 0 radius 1 }",  // touching counts as inside
                             "sphere { center 3 0 0 radius 0.5 perturb 1 sphere { center 1 0 0 radius 0.5 } }",
                             "plane { point 0 -0.5 0 normal 0 1 0 }", "plane { point 0 -2 0 normal 0 -1 0 }",
                             "cylinder { center 5 0 0 axis 0 1 0 radius 1 }",  // unbounded: not judged
                             "union { sphere { center 5 0 0 radius 1 } sphere { center 0 0 0 radius 1 } }",
                             "subtract { sphere { center 0 0 0 radius 1 } sphere { center 5 0 0 radius 1 } }",
                             // empty, but for a reason of its own
                             "intersect { sphere { center -0.5 0 0 radius 0.4 } sphere { center 0.5 0 0 radius 0.4 } }"})
        EXPECT_EQ(outsideDiagnostics(body), Lines{}) << body;
}
