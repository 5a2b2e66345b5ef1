// The validated scene model: plain data, world space, no Vulkan.
//
// This is the third of the scene language's stages (tokens -> syntax tree -> scene model ->
// packed buffers). Everything here is already checked: finite numbers, normalised directions,
// resolved material indices, every shape turned into a world-space quadric.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "caustica/dsl/mesh.hpp"

namespace caustica {

// Where a token or node came from, printed as `file:line:col`.
struct FileLoc {
    std::string file;
    int line = 0;
    int column = 0;
};

// A quadric F(x) = [x 1]^T M [x 1] with M symmetric; inside where F > 0.
struct Quadric {
    glm::dmat4 m{0.0};
};

enum class ShapeKind : std::uint32_t { Sphere, Ellipsoid, Cylinder, Cone, Paraboloid, Plane, General };

// One f * R(x) term: R = Q^3 where Q >= 0, else 0 (paper eq. 1-2).
struct Perturbation {
    double factor = 0.0;
    ShapeKind kind = ShapeKind::General;
    Quadric q;
    FileLoc loc;
};

// A base quadric and its perturbations: F'(x) = F(x) + sum f_i R_i(x).
struct Shape {
    ShapeKind kind = ShapeKind::General;
    Quadric q;
    std::vector<Perturbation> perturbations;
    // World-space box that contains the shape's inside, when it is bounded (sphere, ellipsoid
    // and their positive perturbations); unbounded shapes are clipped by the scene bounds.
    bool bounded = false;
    glm::dvec3 boxMin{0.0}, boxMax{0.0};
    FileLoc loc;
};

enum class NodeOp : std::uint32_t { Shape, Union, Intersect, Subtract };

// An object tree. Union = max, Intersect = min, Subtract(A, B, ...) = min(A, -B, ...).
struct Node {
    NodeOp op = NodeOp::Shape;
    Shape shape;                 // when op == Shape
    std::vector<Node> children;  // otherwise (at least one)
    FileLoc loc;
};

// `transfer { at V key values ... }` in a transparent material: the properties of its inside as
// piecewise-linear functions of the object's field value F' (0 on the surface, growing inwards).
// Each key is its own function over the points that name it, sorted by `at`; a key no point names
// keeps the material's constant, and F' outside a key's points takes its first or last value.
enum class TransferKey : std::uint32_t { Ior, Absorption, Scattering, Emission };
inline constexpr int kTransferKeys = 4;
inline constexpr int kMaxTransferPoints = 64;  // per key
const char* transferKeyName(TransferKey key);

struct TransferPoint {
    double at = 0.0;          // F'
    glm::dvec3 value{0.0};    // ior: x only
    FileLoc loc;
};

struct TransferFunction {
    std::array<std::vector<TransferPoint>, kTransferKeys> keys;  // by TransferKey
    FileLoc loc;
    const std::vector<TransferPoint>& points(TransferKey key) const { return keys[std::size_t(key)]; }
    bool has(TransferKey key) const { return !points(key).empty(); }
    bool given() const {
        for (auto& k : keys)
            if (!k.empty()) return true;
        return false;
    }
};

// The piecewise-linear function through `points` (sorted by `at`) at F' = f, clamped to the
// first and last values outside them; `constant` where there are no points.
glm::dvec3 evaluateTransfer(const std::vector<TransferPoint>& points, double f, const glm::dvec3& constant);

struct Material {
    std::string name;
    bool transparent = false;     // true when `ior`, `scattering` or `emission` was given
    double ior = 1.0;             // transparent only (1 where only a medium was given)
    glm::dvec3 absorption{0.0};   // per metre, Beer-Lambert (transparent only)
    glm::dvec3 scattering{0.0};   // per metre, a participating medium's scattering (transparent only)
    double phase = 0.0;           // Henyey-Greenstein mean cosine g, (-1, 1) (transparent only)
    glm::dvec3 emission{0.0};     // radiance emitted per metre (transparent only)
    double roughness = 0.3;       // Cook-Torrance parameter, (0, 1]
    glm::dvec3 albedo{0.8};       // opaque receivers
    double schlick = 1.0;         // 1 diffuse ... 0 mirror (opaque receivers)
    double coat = 0.0;            // index of a dielectric coat over an opaque receiver, (1, 3]; 0: none
    bool subsurface = false;      // the coat covers a scattering medium (eq. 7), not a diffuse layer (eq. 6)
    glm::dvec3 metal{0.0};        // a metal mirror's reflectance at normal incidence, (0, 1]; 0: not a metal
    TransferFunction transfer;    // transparent only: properties as functions of F' inside the object
    FileLoc loc;
};

struct Object {
    std::string name;
    int material = -1;  // index into Scene::materials
    Node root;
    FileLoc loc;
};

// `mesh NAME { file "..." ... }`: an opaque receiver and occluder made of a glTF model's triangles.
struct Mesh {
    std::string name;
    std::string file;            // as written in the scene (relative to the scene file)
    int material = -1;           // a scene material (opaque) for every triangle, or -1: the glTF's own
    glm::dmat4 transform{1.0};   // the scene's scale, rotate, translate after `file`, on the whole model
    std::shared_ptr<const TriangleMesh> model;  // loaded, in world space (transform applied)
    FileLoc loc;
};

enum class LightFrame : std::uint32_t { World, Camera };

struct Light {
    glm::dvec3 direction{0.0, -1.0, 0.0};  // unit, the direction the light travels
    LightFrame frame = LightFrame::World;  // camera frame: x right, y up, z forward
    glm::dvec3 irradiance{1.0};            // W/m^2 per channel, on a surface facing the light
    FileLoc loc;
};

struct Camera {
    glm::dvec3 eye{0.0, 1.0, 3.0};
    glm::dvec3 target{0.0};
    glm::dvec3 up{0.0, 1.0, 0.0};
    double fov = 40.0;  // vertical, degrees
    FileLoc loc;
};

// Limits the language enforces (documented in README and docs/scene-language.md).
inline constexpr int kMaxImageSize = 8192;
inline constexpr int kMaxSlices = 8192;
inline constexpr int kMaxLights = 8;
inline constexpr double kMaxFilter = 8.0;
inline constexpr double kMaxLightScale = 4.0;  // render.lightScale in (0, kMaxLightScale]
inline constexpr double kMaxGain = 1e6;        // render.maxGain in (0, kMaxGain]
inline constexpr double kMaxTargetError = 1.0;  // render.targetError in (0, kMaxTargetError]
inline constexpr double kMaxBudgetMs = 1e6;     // render.budgetMs in (0, kMaxBudgetMs]
inline constexpr double kDefaultTargetError = 0.02;  // quality auto without `error` or `budget`
// No number in the file or in the validated model (quadric coefficients, boxes) exceeds this in
// magnitude, so that everything stays finite in the GPU's single precision.
inline constexpr double kMaxMagnitude = 1e30;

struct RenderSettings {
    int width = 640;
    int height = 480;
    int slices = 256;
    double filter = 1.0;     // light filter kernel width, in light texels (0 = no filter)
    double lightScale = 1.0; // light grid resolution relative to the image
    double maxGain = 64.0;   // bound on the caustic gain of the gather transport: per plane, and in total
    bool gather = false;     // light transport: false = forward splat (conserves energy), true = the paper's backward gather
    bool deposits = true;    // forward transport: receivers lit by the flux the light rays deposit where they meet them
    // quality auto: slices, light_scale and filter are chosen for a target error or a frame time
    // (caustica/quality.hpp, docs/quality.md) rather than taken from the file.
    bool autoQuality = false;
    double targetError = 0.0;  // error: target mean relative error against the converged sweep (0: none given)
    double budgetMs = 0.0;     // budget: GPU time of a frame in milliseconds (0: none given)
};

struct Bounds {
    glm::dvec3 min{-2.0};
    glm::dvec3 max{2.0};
    bool given = false;
};

struct Scene {
    std::string name;  // file stem, e.g. "fig4-ellipsoid"
    RenderSettings render;
    Camera camera;
    std::vector<Light> lights;
    glm::dvec3 environment{0.0};
    Bounds bounds;
    std::vector<Material> materials;
    std::vector<Object> objects;  // later objects win where they overlap
    std::vector<Mesh> meshes;     // opaque triangle meshes (glTF)
};

}  // namespace caustica
