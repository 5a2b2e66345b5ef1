// Packing of a validated scene model into the std430 buffers the shaders read
// (glsl/common/caustica_shared.h), and the per-frame parameters of a sweep.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include <glm/glm.hpp>

#include <caustica/dsl/scene.hpp>
#include <caustica_shared.h>

namespace caustica {

struct PackedScene {
    std::vector<gpu::GpuShape> shapes;
    std::vector<gpu::GpuPerturbation> perturbations;
    std::vector<gpu::GpuNode> nodes;  // one postfix program per object
    std::vector<gpu::GpuObject> objects;
    std::vector<gpu::GpuMaterial> materials;
    // Opaque objects inside the bounds that have a slot for the light deposited on them
    // (GpuObject.receiverSlot), at most gpu::MAX_RECEIVER_SLOTS.
    std::uint32_t receiverSlots = 0;
    // The meshes (objects fieldObjects .. objects.size() - 1, after the functional ones): every
    // mesh's triangles in one hierarchy, in its leaf order.
    std::uint32_t fieldObjects = 0;
    std::vector<gpu::GpuBvhNode> meshNodes;
    std::vector<gpu::GpuTriangle> meshTriangles;
    std::vector<gpu::GpuTriangleShading> meshShading;
    std::vector<gpu::GpuMeshMaterial> meshMaterials;
    std::vector<std::uint32_t> meshTexels;  // RGBA8, sRGB
    // The materials' transfer functions (GpuMaterial.transfer - 1 is the first entry of a table).
    std::vector<gpu::GpuTransferEntry> transfer;
    double bvhBuildSeconds = 0.0;           // the hierarchy's build (wall time; 0 where it was cached)
};

// Schlick's parameter (1 diffuse .. 0 mirror) for a glTF material (docs/method.md): a dielectric
// (metallic 0) is diffuse (its few per cent of specular reflection are left out), a metal has
// Schlick's distribution with the alpha^2 of glTF's GGX (alpha = roughness^2), and metallic
// blends the two.
double schlickOfGltf(double metallic, double roughness);

// Checks a scene model that did not come from the scene language (an embedding program built it):
// the language's limits, finite numbers, valid material indices, lights from the viewer's
// hemisphere. Throws std::invalid_argument naming the field. packScene calls it.
void checkSceneModel(const Scene& scene);

struct MeshBvh;
// The last hierarchy a packer built and the models it was built over: a scene whose meshes have
// the same models (the same loaded TriangleMesh objects, in the same order) reuses it, so that a
// viewer's frames and a batch's renders of one scene build it once. Not thread-safe: one per
// renderer.
struct MeshBvhCache {
    std::vector<std::shared_ptr<const TriangleMesh>> models;
    std::shared_ptr<const MeshBvh> bvh;
};

// Throws std::invalid_argument when the model is invalid (checkSceneModel) or a tree is deeper
// than the shader's stack (gpu::CSG_STACK). With a cache, an unchanged set of mesh models keeps
// its hierarchy (PackedScene::bvhBuildSeconds is then 0).
PackedScene packScene(const Scene& scene, MeshBvhCache* cache = nullptr);

// Camera basis, depth range of the planes over the bounds, light grid over the bounds, lights in
// world space, image sizes from scene.render.
gpu::FrameParams makeFrameParams(const Scene& scene);

// How the sweep carries light from plane to plane (FrameParams.transport for the shaders): the
// forward transport's light rays, or the paper's gather. The host reads and writes it only here.
enum class LightTransportKind : std::uint8_t { Forward, Gather };
LightTransportKind lightTransportOf(const gpu::FrameParams& frame);
void setLightTransport(gpu::FrameParams& frame, LightTransportKind kind);

// The bounds' eight corners in camera space (x = right, y = up, z = depth along forward), from
// the frame's eye and basis, and the box, in camera x and y, of their cross-section with the plane
// at depth z (false when the plane misses the bounds). The planes and the light grids are laid
// out over these; the renderer sweeps only the light texels near each plane's cross-section.
using CameraCorners = std::array<glm::dvec3, 8>;
CameraCorners cameraSpaceCorners(const glm::dvec3& boundsMin, const glm::dvec3& boundsMax, const glm::dvec3& eye,
                                 const glm::dvec3& right, const glm::dvec3& up, const glm::dvec3& forward);
bool crossSectionBox(const CameraCorners& corners, double z, glm::dvec2& lo, glm::dvec2& hi);

// Texels along the light grid's long side at the least: a tiny image (or a coarse light_scale on a
// small one) still resolves shadows and caustics over the bounds, instead of smearing one or two
// texels' light over all of them.
inline constexpr int kMinLightGridSize = 16;

// Texels the bounds' widest cross-section with a plane must span (on its long side) for the
// lights to deposit their flux on the receivers (GpuLight.deposits): the light rays are one
// per texel, and a receiver is lit by the rays that meet it. Light nearly across the view
// shears the grid over far more than the bounds, so few rays meet them; there the receivers
// look the light up on the plane before them instead.
inline constexpr double kMinDepositTexels = 8.0;

// Texels along the light grid's long side for the given image size (its long side) and
// scene.render.lightScale: imageSize * lightScale, and kMinLightGridSize at the least.
int lightGridSize(int imageSize, double lightScale);

}  // namespace caustica
