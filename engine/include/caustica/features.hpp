// What a validated scene uses, derived from the plain-data model (no Vulkan): per object and for
// the whole scene. The renderer turns the whole-scene features into specialization constants
// (glsl/common/caustica_shared.h, SPEC_*), so that a scene does not pay for what it cannot show: no
// perturbation loop without perturbations, no tree program without tree operations, no index
// gradients without a change of index, no media without transparent objects.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <caustica/dsl/scene.hpp>

namespace caustica {

namespace vk {
class SpecConstants;
}

struct ObjectFeatures {
    std::string name;
    int shapes = 0;                // leaves of the tree
    int maxPerturbations = 0;      // most perturbations on one of its shapes
    int totalPerturbations = 0;
    bool hasUnion = false, hasIntersect = false, hasSubtract = false;
    bool transparent = false;      // its material has an index of refraction
    bool changesIndex = false;     // transparent with ior != 1
    bool absorbs = false;          // transparent with a non-zero absorption
    bool coated = false;           // an opaque receiver under a coat
    bool metal = false;            // a metal mirror
    bool scatters = false;         // transparent with a non-zero scattering (a participating medium)
    bool emits = false;            // transparent with a non-zero emission
    bool transfer = false;         // transparent with a transfer function (inner structure, graded index)
    bool unbounded = false;        // a shape without a box of its own: clipped by the bounds
    bool csg() const { return hasUnion || hasIntersect || hasSubtract; }
};

struct SceneFeatures {
    std::vector<ObjectFeatures> objects;
    int maxPerturbations = 0;      // over every shape of every object
    int totalPerturbations = 0;
    bool hasUnion = false, hasIntersect = false, hasSubtract = false;
    bool hasTransparent = false;   // any transparent medium
    bool hasRefraction = false;    // any transparent medium with ior != 1
    bool hasAbsorption = false;
    bool hasCoated = false;        // any receiver with a coat (layered shading)
    bool hasMetal = false;         // any metal mirror
    bool hasScattering = false;    // any medium that scatters (extinction, in-scattering)
    bool hasEmission = false;      // any medium that emits
    bool hasTransfer = false;      // any transparent medium with a transfer function
    bool hasOpaque = false;        // any receiver
    int lights = 0;                // lights the sweep carries (at most gpu::MAX_LIGHTS)
    bool environment = false;      // non-zero environment radiance
    bool boundsGiven = false;      // the scene states its bounds
    bool clipped = false;          // some shape is unbounded and clipped by the bounds
    std::size_t meshTriangles = 0; // triangles of the scene's meshes (0: no meshes)
    bool csg() const { return hasUnion || hasIntersect || hasSubtract; }
};

SceneFeatures deriveFeatures(const Scene& scene);

// The specialization constants of the sweep's shaders for these features. Constants left unset
// keep their defaults, which mean "general": every feature on.
vk::SpecConstants specializationConstants(const SceneFeatures& features);

// One line, e.g. "perturbations<=3 csg=subtract,intersect transparent refraction absorption lights=1".
std::string describe(const SceneFeatures& features);

}  // namespace caustica
