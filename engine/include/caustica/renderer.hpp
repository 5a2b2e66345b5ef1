// The plane sweep on the GPU: a scene model in, a linear RGBA image out.
//
//   vk::Context context({.validate = false});
//   Renderer renderer(context);
//   RenderResult r = renderer.render(scene);   // r.image, r.gpuMs, r.wallMs
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

#include <caustica/dsl/scene.hpp>
#include <caustica/image.hpp>
#include <caustica/pack.hpp>

namespace caustica {

namespace vk {
class Context;
}

// A render asks for more than the device has (image dimension, array layers, buffer range,
// allocation size or memory). `setting()` names the render setting to lower (a --set key:
// "width", "height", "light_scale", ...).
class ResourceError : public std::runtime_error {
public:
    ResourceError(std::string setting, const std::string& message)
        : std::runtime_error(message), setting_(std::move(setting)) {}
    const std::string& setting() const noexcept { return setting_; }

private:
    std::string setting_;
};

// Sizes of one sweep, as the shaders see them (FrameParams.image, .counts, .sweep).
struct SweepSize {
    std::uint32_t width = 0, height = 0;            // view rays
    std::uint32_t lightWidth = 0, lightHeight = 0;  // light grid
    std::uint32_t lights = 0;
    std::uint32_t planes = 0;
    LightTransportKind transport = LightTransportKind::Forward;  // the forward one keeps a ray per light texel
    std::uint32_t receiverSlots = 0;    // receivers the forward transport deposits light on (PackedScene)
    std::uint32_t viewRecords = 0;      // the pool of light records the view rays may leave (0: they need no light)
    // The scene's buffers as uploaded (each at least 16 bytes), by their place in kSceneInputs.
    std::uint64_t bufferBytes[12] = {};
};

// The bindings of the scene's buffers: the frame, the functional objects' arrays, the meshes'.
inline constexpr std::uint32_t kSceneInputs[] = {
    gpu::BINDING_FRAME,        gpu::BINDING_SHAPES,         gpu::BINDING_PERTURBATIONS, gpu::BINDING_NODES,
    gpu::BINDING_OBJECTS,      gpu::BINDING_MATERIALS,      gpu::BINDING_MESH_NODES,    gpu::BINDING_MESH_TRIANGLES,
    gpu::BINDING_MESH_SHADING, gpu::BINDING_MESH_MATERIALS, gpu::BINDING_MESH_TEXELS, gpu::BINDING_TRANSFER};
static_assert(std::size(kSceneInputs) == std::size(SweepSize{}.bufferBytes));

SweepSize sweepSize(const gpu::FrameParams& frame, const PackedScene& packed);

// Memory a sweep needs, computed before anything is allocated.
struct MemoryEstimate {
    std::uint64_t viewImages = 0;   // 4 x width x height x 16
    std::uint64_t lightImages = 0;  // 2 x lightWidth x lightHeight x (2 x lights) x 16
    std::uint64_t buffers = 0;      // the scene's storage buffers
    std::uint64_t readback = 0;     // host-visible copy of the radiance, width x height x 16
    std::uint64_t viewRecords = 0;  // the view rays' light records and their index (included in buffers)
    std::uint64_t deviceBytes() const { return viewImages + lightImages + buffers; }
    std::uint64_t totalBytes() const { return deviceBytes() + readback; }
};

MemoryEstimate estimateMemory(const SweepSize& size);

// Throws ResourceError unless the sweep fits the device's limits (maxImageDimension2D,
// maxImageArrayLayers, maxStorageBufferRange, maxMemoryAllocationSize) and its memory heaps
// (VK_EXT_memory_budget where present).
void checkResources(const vk::Context& context, const SweepSize& size);

// Leaves the receivers' deposits out of `size` where the sweep with them does not pass
// checkResources; returns why ("" where they fit, or there are none). Renderer::render does
// this before checking the sweep itself.
std::string fitReceiverDeposits(const vk::Context& context, SweepSize& size);

struct RenderOptions {
    // Called after each submission with the planes done so far and the plane count.
    std::function<void(int planesDone, int planes)> progress;
    // Target GPU time of one submission; the planes per submission adapt to it, so no
    // submission runs long enough to trip a GPU watchdog.
    double submissionTargetMs = 100.0;
    // Planes in the first submission, before any timing is known.
    int firstSubmissionPlanes = 4;
    // Specialize the shaders to the scene's features (features.hpp); false: the general
    // pipelines, built without specialization constants. Both give the same image.
    bool specialize = true;
    // Sweep only the planes from just in front of the objects' boxes to just behind them: in
    // front the light meets nothing and the view rays cross nothing, behind no ray can cross a
    // surface any more. Gives the same image.
    bool skipEmptyPlanes = true;
    // End view rays that, outside every object, meet no object's box: they see the environment.
    // Gives the same image.
    bool skipEmptyPixels = true;
    // Sweep only the light texels near the bounds' cross-section with each plane: outside the
    // bounds the light is either still what it was on entering the grid or has left the bounds
    // for good. Gives the same image.
    bool skipLightOutsideBounds = true;
    // Forward transport: sweep only the light texels whose light can still reach a point the view
    // rays look up (without refraction in view, the texel columns that meet the view frustum on
    // this plane or a later one, or can still be refracted). Gives the same image.
    bool skipInvisibleLight = true;
    // Forward transport, where every receiver is lit by deposits: step plane by plane only the
    // light rays that a transparent object may refract (and those whose light a highlight looks
    // up); the others keep their texel column and go straight to the receiver they meet, in one
    // pass (light_straight.comp). Gives the same image.
    bool skipStraightLight = true;
    // Timestamps around every light pass and view pass (RenderResult::lightMs, viewMs).
    bool passTimings = false;
    // The per-plane view pass the sweep had before the view rays were traced in one dispatch
    // (view_step.comp, one dispatch per plane): kept as the test oracle of view_trace.comp.
    bool perPlaneView = false;
};

// Light of one light that the forward transport could not follow, as luminance flux (the
// light's irradiance times square metres, measured perpendicular to the camera axis): reflected
// at interfaces (Fresnel), and turned back against the sweep (refraction or total internal
// reflection sent it toward the camera). The reference follows both; the sweep drops them.
struct LightLedger {
    double reflected = 0.0;
    double turnedBack = 0.0;
    double intoBounds = 0.0;  // the light's flux into the bounds (irradiance x their area seen along it), for scale
};

// One named section of the sweep's commands.
struct PassTime {
    std::string name;
    double ms = -1.0;
    std::uint64_t dispatches = 0;
};

struct RenderResult {
    ImageRGBA image;                // linear radiance, row 0 = top row
    double gpuMs = -1.0;            // GPU time of the sweep (sum over submissions); < 0: no timestamps
    double wallMs = 0.0;            // host time of render(), upload and readback included
    std::uint64_t dispatches = 0;
    std::uint64_t barriers = 0;
    std::uint64_t submissions = 0;
    int planes = 0;
    int firstPlane = 1, lastPlane = 0;  // the planes the light and view steps swept, inclusive
    double lightMs = -1.0;              // with RenderOptions::passTimings: GPU time of the light passes
    double viewMs = -1.0;               // ... and of the view passes (initialisation and finish included)
    // The sweep's named sections (light start, view trace, light classify, light steps, light
    // resolve, view answers, view finish): GPU time with RenderOptions::passTimings (else -1) and dispatches, summed over planes.
    std::vector<PassTime> sections;
    std::string specialization;         // the specialization constants used ("" = general)
    std::uint64_t lightTexelsSwept = 0;   // light texels swept, summed over the stepped planes and lights
    std::uint64_t lightTexelsInGrid = 0;  // ... and the texels of the whole grids on those planes
    MemoryEstimate memory;
    std::vector<LightLedger> lightLedger;  // per light, with the forward transport; empty with the gather
    std::uint32_t receiverSlots = 0;       // receivers lit by deposits (0: every receiver looked the light up)
    std::uint64_t viewRecords = 0;         // light records the view rays left (highlights, receivers looking the light up)
    std::uint64_t viewRecordsDropped = 0;  // ... and those the full pool left out (their light is missing)
    std::uint32_t mediumStride = 0;        // plane steps one in-scattering record covers (0: no scattering medium)
    std::string depositsLeftOut;           // why the scene's receivers could have had deposits but had none ("" = they had, or could not)
    std::uint64_t meshTriangles = 0;       // triangles of the scene's meshes
    double bvhBuildMs = 0.0;               // the meshes' hierarchy built for this render (0: none, or kept from the last)
    bool gpuTimeAvailable() const { return gpuMs >= 0.0; }
};

// The device's floor for a scene (Renderer::probe): one dispatch that does per pixel and plane
// only an object's field (value and gradient) and a refraction update, over the planes the sweep
// steps.
struct ProbeResult {
    double gpuMs = -1.0;  // < 0: no timestamps
    int firstPlane = 1, lastPlane = 0;
};

// Renders scene models with one context. Pipelines persist across renders; images and buffers
// are kept while the sizes stay the same (interactive re-renders allocate nothing).
class Renderer {
public:
    explicit Renderer(vk::Context& context);
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    RenderResult render(const Scene& scene, const RenderOptions& options = {});
    // Times the floor kernel (bench_probe.comp) on the scene's sweep size (`caustica bench --probe`).
    ProbeResult probe(const Scene& scene);

    vk::Context& context() const noexcept { return *context_; }

private:
    struct Impl;
    vk::Context* context_;
    std::unique_ptr<Impl> impl_;
};

}  // namespace caustica
