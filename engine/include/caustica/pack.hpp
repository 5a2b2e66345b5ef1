// Packing of a validated scene model into the std430 buffers the shaders read
// (glsl/caustica_shared.h), and the per-frame parameters of a sweep.
#pragma once

#include <vector>

#include <caustica/dsl/scene.hpp>
#include <caustica_shared.h>

namespace caustica {

struct PackedScene {
    std::vector<gpu::GpuShape> shapes;
    std::vector<gpu::GpuPerturbation> perturbations;
    std::vector<gpu::GpuNode> nodes;  // one postfix program per object
    std::vector<gpu::GpuObject> objects;
    std::vector<gpu::GpuMaterial> materials;
};

// Checks a scene model that did not come from the scene language (an embedding program built it):
// the language's limits, finite numbers, valid material indices, lights from the viewer's
// hemisphere. Throws std::invalid_argument naming the field. packScene calls it.
void checkSceneModel(const Scene& scene);

// Throws std::invalid_argument when the model is invalid (checkSceneModel) or a tree is deeper
// than the shader's stack (gpu::CSG_STACK).
PackedScene packScene(const Scene& scene);

// Camera basis, depth range of the planes over the bounds, light grid over the bounds, lights in
// world space, image sizes from scene.render.
gpu::FrameParams makeFrameParams(const Scene& scene);

// Size of the light grid for the given image size and scene.render.lightScale.
int lightGridSize(int imageSize, double lightScale);

}  // namespace caustica
