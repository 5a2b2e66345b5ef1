// The reference renderer's host side: its buffers (its layout: kReferenceBindings), the passes
// and their adaptive submissions, and the resolve of the accumulated sums into an image.
#include <caustica/reference.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

#include <caustica/bindings.hpp>
#include <caustica/evaluate.hpp>
#include <caustica/pack.hpp>
#include <caustica/vk/commands.hpp>
#include <caustica/vk/context.hpp>
#include <caustica/vk/memory.hpp>
#include <caustica/vk/pipeline.hpp>
#include <reference_shared.h>

#include "vk/struct.hpp"

#include <caustica/shaders/reference_camera.h>
#include <caustica/shaders/reference_light.h>

namespace caustica {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
    return std::chrono::duration<double>(Clock::now() - start).count();
}

// A device-local storage buffer holding `data`, bound at `binding` and named by the layout's table.
template <class T>
vk::Buffer makeStorage(vk::Context& context, vk::CommandStream& stream, vk::DescriptorLayout& layout,
                       std::uint32_t binding, const std::vector<T>& data) {
    const VkDeviceSize bytes = std::max<VkDeviceSize>(16, data.size() * sizeof(T));
    vk::Buffer buffer(context, bytes,
                      VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
                          VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                      vk::MemoryUse::DeviceLocal, layout.spec(binding).name);
    if (!data.empty()) vk::upload(stream, buffer, data.data(), data.size() * sizeof(T));
    layout.bind(binding, buffer);
    return buffer;
}

// Launch rectangle of a directional light: perpendicular to its direction, behind the bounds,
// covering their projection along the light.
gpu::ReferenceLaunch launchRectangle(const Scene& scene, const glm::dvec3& direction) {
    const glm::dvec3 d = glm::normalize(direction);
    const glm::dvec3 a = std::abs(d.x) > 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(1, 0, 0);
    const glm::dvec3 u = glm::normalize(glm::cross(a, d));
    const glm::dvec3 v = glm::cross(d, u);
    const double inf = std::numeric_limits<double>::infinity();
    glm::dvec3 lo(inf), hi(-inf);
    for (int i = 0; i < 8; ++i) {
        const glm::dvec3 c((i & 1) ? scene.bounds.max.x : scene.bounds.min.x,
                           (i & 2) ? scene.bounds.max.y : scene.bounds.min.y,
                           (i & 4) ? scene.bounds.max.z : scene.bounds.min.z);
        const glm::dvec3 p(glm::dot(c, u), glm::dot(c, v), glm::dot(c, d));
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    const double margin = 1e-3 * glm::length(scene.bounds.max - scene.bounds.min);
    lo -= glm::dvec3(margin);
    hi += glm::dvec3(margin);
    const glm::dvec3 origin = lo.x * u + lo.y * v + (lo.z - margin) * d;
    gpu::ReferenceLaunch launch{};
    const double area = (hi.x - lo.x) * (hi.y - lo.y);
    launch.origin = glm::vec3(origin);
    launch.area = float(area);
    launch.edgeU = glm::vec3((hi.x - lo.x) * u);
    launch.edgeV = glm::vec3((hi.y - lo.y) * v);
    return launch;
}

void hostReadBarrier(VkCommandBuffer commands) {
    auto barrier = vk::make<VkMemoryBarrier2>(VK_STRUCTURE_TYPE_MEMORY_BARRIER_2);
    barrier.srcStageMask = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
    barrier.srcAccessMask = VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT;
    barrier.dstStageMask = VK_PIPELINE_STAGE_2_HOST_BIT | VK_PIPELINE_STAGE_2_COPY_BIT;
    barrier.dstAccessMask = VK_ACCESS_2_HOST_READ_BIT | VK_ACCESS_2_TRANSFER_READ_BIT;
    auto dep = vk::make<VkDependencyInfo>(VK_STRUCTURE_TYPE_DEPENDENCY_INFO);
    dep.memoryBarrierCount = 1;
    dep.pMemoryBarriers = &barrier;
    vkCmdPipelineBarrier2(commands, &dep);
}

}  // namespace

struct ReferenceRenderer::Impl {
    explicit Impl(vk::Context& context)
        : layout(context), pipelines(context, layout.pipelineLayout()), stream(context, "reference") {}
    ReferenceLayout layout;
    vk::PipelineCache pipelines;
    vk::CommandStream stream;
};

ReferenceRenderer::ReferenceRenderer(vk::Context& context)
    : context_(&context), impl_(std::make_unique<Impl>(context)) {}

ReferenceRenderer::~ReferenceRenderer() = default;

namespace {

// What one render sets up before its passes: the scene as packed, the parameters the shaders
// read, and the sizes of the buffers.
struct ReferenceSetup {
    Scene scene;
    PackedScene packed;
    gpu::FrameParams frame{};
    gpu::ReferenceParams params{};
    int width = 0, height = 0;
    std::size_t pixels = 0;
    double scale = 1.0;      // fixed-point units per unit of splatted radiance
    double radius0 = 0.0;    // the photon gather radius of pass 0 (m)
    bool density = false;    // photon density estimation (visible points and their grid)
    VkDeviceSize visibleBytes = 16, gridBytes = 16;
    std::uint32_t cameraItems = 0, lightItems = 0;
};

void checkOptions(const Scene& scene, const ReferenceOptions& options) {
    const int width = scene.render.width, height = scene.render.height;
    if (width <= 0 || height <= 0 || width > kMaxImageSize || height > kMaxImageSize)
        throw std::invalid_argument(fmt::format("image size {}x{} is out of range", width, height));
    if (options.spp <= 0 && options.timeSeconds <= 0.0)
        throw std::invalid_argument("the reference needs spp > 0 or a time > 0");
    if (!(options.lightPathsPerPixel >= 0.0) || options.maxDepth < 1)
        throw std::invalid_argument("lightPathsPerPixel must be >= 0 and maxDepth >= 1");
}

void checkPerturbations(const PackedScene& packed) {
    for (const auto& s : packed.shapes)
        if (s.perturbationCount > gpu::REF_MAX_PERTURBATIONS)
            throw std::invalid_argument(fmt::format("a shape has {} perturbations; the reference evaluates at most {}",
                                                    s.perturbationCount, gpu::REF_MAX_PERTURBATIONS));
}

// The lights' launch rectangles, and the fixed point of the splat sums: a typical splat (a
// photon on a Lambertian receiver at the bounds' distance) becomes about 2^20 units, far above
// the rounding and far below the 64-bit sums' range.
void launchLights(ReferenceSetup& r, double pixelArea, double distance) {
    const std::uint32_t lights = r.frame.lightCount;
    double maxFlux = 0.0;
    for (std::uint32_t l = 0; l < lights; ++l) {
        r.params.launch[l] = launchRectangle(r.scene, glm::dvec3(r.frame.lights[l].direction));
        const glm::dvec3 e(r.frame.lights[l].irradiance);
        maxFlux = std::max(maxFlux, std::max({e.x, e.y, e.z}) * double(r.params.launch[l].area) * lights);
    }
    const double typical = maxFlux / (3.14159265358979 * distance * distance * pixelArea);
    const double scale = typical > 0.0 && std::isfinite(typical) ? std::ldexp(1.0, 20) / typical : 1.0;
    r.scale = std::clamp(scale, 1e-30, 1e30);
}

// Visible points per pixel: a receiver and up to three interfaces met from inside, fewer where
// the device's storage-buffer range does not hold them (the coverage then says so); and the hash
// grid over them.
void sizeVisiblePoints(ReferenceSetup& r, VkDeviceSize range) {
    const std::size_t pixels = r.pixels;
    const std::size_t fitting =
        std::size_t(range / (VkDeviceSize(std::max<std::size_t>(pixels, 1)) * sizeof(gpu::VisiblePoint)));
    const std::size_t slots = std::min<std::size_t>(gpu::REF_MAX_VISIBLE_SLOTS, fitting);
    if (r.density && slots < 2)
        throw std::invalid_argument(fmt::format(
            "the reference's visible points at {}x{} need {} bytes, the device allows {} (maxStorageBufferRange); "
            "render a smaller image or turn density estimation off (photon radius 0)",
            r.width, r.height, 2 * pixels * sizeof(gpu::VisiblePoint), range));
    if (!r.density) return;
    std::size_t heads = 1024;
    while (heads < slots * pixels) heads *= 2;
    r.gridBytes = VkDeviceSize(heads + slots * pixels) * sizeof(std::uint32_t);
    while (r.gridBytes > range && heads > 1024) {  // fewer heads, longer lists
        heads /= 2;
        r.gridBytes = VkDeviceSize(heads + slots * pixels) * sizeof(std::uint32_t);
    }
    r.params.gridMask = std::uint32_t(heads - 1);
    r.params.visibleSlots = std::uint32_t(slots);
    r.visibleBytes = VkDeviceSize(slots) * pixels * sizeof(gpu::VisiblePoint);
}

ReferenceSetup setUp(const Scene& sceneIn, const ReferenceOptions& options, VkDeviceSize storageRange) {
    ReferenceSetup r;
    r.scene = sceneIn;
    if (options.width > 0) r.scene.render.width = options.width;
    if (options.height > 0) r.scene.render.height = options.height;
    checkOptions(r.scene, options);
    r.width = r.scene.render.width;
    r.height = r.scene.render.height;
    r.pixels = std::size_t(r.width) * std::size_t(r.height);
    r.packed = packScene(r.scene);
    checkPerturbations(r.packed);
    r.frame = makeFrameParams(r.scene);
    const std::uint32_t lights = r.frame.lightCount;
    const Scene& scene = r.scene;

    const double diagonal = glm::length(scene.bounds.max - scene.bounds.min);
    const double tanHalf = r.frame.tanHalfFov, aspect = r.frame.aspect;
    const double pixelArea = (2.0 * tanHalf * aspect / r.width) * (2.0 * tanHalf / r.height);
    const glm::dvec3 centre = 0.5 * (scene.bounds.min + scene.bounds.max);
    const double distance = std::max(glm::length(centre - scene.camera.eye), 1e-3 * diagonal);

    std::uint32_t flags = 0;
    if (options.lightTraceDirect) flags |= gpu::REF_FLAG_LIGHT_TRACE_DIRECT;
    r.params.maxDepth = std::uint32_t(options.maxDepth);
    r.params.rouletteDepth = std::uint32_t(std::max(options.rouletteDepth, 1));
    r.params.flags = flags;
    r.params.lightCount = lights;
    launchLights(r, pixelArea, distance);
    r.params.searchLeaf = float(options.searchLeaf * diagonal);
    r.params.surfaceOffset = float(options.surfaceOffset * diagonal);
    r.params.fixedPointScale = float(r.scale);
    r.params.pixelArea = float(pixelArea);
    // Photon density estimation: the gather radius starts at photonRadius pixels at the bounds'
    // distance and shrinks as pass^(-1/6) (alpha = 2/3 of progressive photon mapping), so that
    // the bias vanishes while every pass still finds photons.
    const bool lightPassOn = options.lightPass && lights > 0 && options.lightPathsPerPixel > 0.0;
    r.density = lightPassOn && options.cameraPass && options.photonRadius > 0.0;
    r.radius0 = options.photonRadius * distance * 2.0 * tanHalf / r.height;
    sizeVisiblePoints(r, storageRange);
    const int eyeObject = classifyPoint(r.packed, scene.bounds.min, scene.bounds.max, scene.camera.eye);
    r.params.eye = glm::vec3(scene.camera.eye);
    r.params.eyeObject = float(eyeObject + 1);

    r.cameraItems = options.cameraPass ? std::uint32_t(r.pixels) : 0u;
    r.lightItems = lightPassOn ? std::uint32_t(std::clamp(std::llround(double(r.pixels) * options.lightPathsPerPixel),
                                                          1LL, (long long)(std::numeric_limits<std::int32_t>::max())))
                               : 0u;
    return r;
}

// The render's buffers, bound to the layout; the sums start at zero.
struct ReferenceBuffers {
    std::vector<vk::Buffer> inputs;  // frame, scene arrays, params
    vk::Buffer cameraSum, splatSum, visible, grid;
};

ReferenceBuffers makeBuffers(vk::Context& context, vk::CommandStream& stream, vk::DescriptorLayout& layout,
                             const ReferenceSetup& r) {
    std::vector<vk::Buffer> inputs;
    auto input = [&](std::uint32_t binding, const auto& data) {
        inputs.push_back(makeStorage(context, stream, layout, binding, data));
    };
    input(gpu::BINDING_FRAME, std::vector<gpu::FrameParams>{r.frame});
    input(gpu::BINDING_SHAPES, r.packed.shapes);
    input(gpu::BINDING_PERTURBATIONS, r.packed.perturbations);
    input(gpu::BINDING_NODES, r.packed.nodes);
    input(gpu::BINDING_OBJECTS, r.packed.objects);
    input(gpu::BINDING_MATERIALS, r.packed.materials);
    input(gpu::BINDING_MESH_NODES, r.packed.meshNodes);
    input(gpu::BINDING_MESH_TRIANGLES, r.packed.meshTriangles);
    input(gpu::BINDING_MESH_SHADING, r.packed.meshShading);
    input(gpu::BINDING_MESH_MATERIALS, r.packed.meshMaterials);
    input(gpu::BINDING_MESH_TEXELS, r.packed.meshTexels);
    input(gpu::BINDING_TRANSFER, r.packed.transfer);
    input(gpu::BINDING_REF_PARAMS, std::vector<gpu::ReferenceParams>{r.params});
    // The sums start at zero (filled below), so they need no upload.
    auto sums = [&](std::uint32_t binding, VkDeviceSize bytes) {
        vk::Buffer b(context, bytes,
                     VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                     vk::MemoryUse::DeviceLocal, layout.spec(binding).name);
        layout.bind(binding, b);
        return b;
    };
    ReferenceBuffers out{std::move(inputs), sums(gpu::BINDING_REF_CAMERA, r.pixels * 32),
                         sums(gpu::BINDING_REF_SPLAT, r.pixels * 32), sums(gpu::BINDING_REF_VISIBLE, r.visibleBytes),
                         sums(gpu::BINDING_REF_GRID, r.gridBytes)};
    vk::Recorder rec(stream.begin());
    for (const vk::Buffer* b : {&out.cameraSum, &out.splatSum, &out.visible, &out.grid})
        vkCmdFillBuffer(rec.commands(), b->get(), 0, VK_WHOLE_SIZE, 0u);
    rec.transferToCompute();
    stream.submit();
    return out;
}

// The passes of one render: camera and light passes in turn, each split into submissions whose
// work items adapt to the measured time of the previous one, until the passes, the time or a
// cancellation say stop.
class PassLoop {
public:
    PassLoop(const ReferenceSetup& r, const ReferenceOptions& options, vk::CommandStream& stream,
             const vk::DescriptorLayout& layout, const ReferenceBuffers& buffers, ReferenceStats& stats,
             Clock::time_point start)
        : r_(r), options_(options), stream_(stream), layout_(layout), buffers_(buffers), stats_(stats), start_(start) {}

    void run(VkPipeline camera, VkPipeline light) {
        const int targetPasses = options_.spp > 0 ? options_.spp : 0;
        for (std::uint32_t pass = 0;; ++pass) {
            if (targetPasses > 0 && int(pass) >= targetPasses) break;
            if (shouldStop()) break;
            const double cameraShare = r_.lightItems == 0 ? 1.0 : (r_.cameraItems > 0 ? 0.5 : 0.0);
            if (r_.cameraItems > 0 && !runPass(kCamera, camera, r_.cameraItems, pass, 0.0, cameraShare)) break;
            if (r_.lightItems > 0 && !runPass(kLight, light, r_.lightItems, pass, cameraShare, 1.0 - cameraShare)) break;
            stats_.passes++;
        }
    }

private:
    static constexpr int kCamera = 0, kLight = 1;

    bool shouldStop() {
        if (options_.cancel && options_.cancel->load()) {
            stats_.cancelled = true;
            return true;
        }
        return options_.timeSeconds > 0.0 && secondsSince(start_) >= options_.timeSeconds;
    }

    void report(double passFraction) const {
        if (!options_.progress) return;
        const int targetPasses = options_.spp > 0 ? options_.spp : 0;
        const double budget = options_.timeSeconds;
        ReferenceProgress p;
        p.passes = stats_.passes;
        p.targetPasses = targetPasses;
        p.elapsedSeconds = secondsSince(start_);
        const double done = stats_.passes + passFraction;
        if (budget > 0.0) p.estimatedSeconds = budget;
        if (targetPasses > 0 && done > 0.0) {
            const double bySpp = p.elapsedSeconds * targetPasses / done;
            p.estimatedSeconds = budget > 0.0 ? std::min(budget, bySpp) : bySpp;
        }
        p.cameraPaths = stats_.cameraPaths;
        p.lightPaths = stats_.lightPaths;
        p.submissions = stats_.submissions;
        options_.progress(p);
    }

    // One submission of `count` work items from `offset`; returns its wall time in ms.
    double submit(int kind, VkPipeline pipeline, std::uint32_t pass, std::uint32_t offset, std::uint32_t count,
                  std::uint32_t items) {
        gpu::ReferencePush push{};
        push.pass = pass;
        push.seedLo = std::uint32_t(options_.seed & 0xffffffffu);
        push.seedHi = std::uint32_t(options_.seed >> 32);
        push.offset = offset;
        push.count = count;
        push.items = items;
        push.radius = float(r_.radius0 * std::pow(double(pass) + 1.0, -1.0 / 6.0));
        const auto t0 = Clock::now();
        vk::Recorder rec(stream_.begin());
        rec.computeToCompute();  // the previous submission's sums before this one's
        // Each pass's camera paths start an empty grid of visible points.
        if (kind == kCamera && offset == 0 && r_.density) rec.rezeroForCompute(buffers_.grid.get());
        rec.bindPipeline(pipeline);
        rec.bindDescriptorSet(layout_.pipelineLayout(), layout_.set());
        rec.push(layout_.pipelineLayout(), &push, sizeof(push));
        rec.dispatchCovering(count, 1, gpu::REF_WORKGROUP, 1);
        stream_.submit();
        return 1e3 * secondsSince(t0);
    }

    // Runs one pass of `pipeline` over `items` work items; false when stopped part way.
    bool runPass(int kind, VkPipeline pipeline, std::uint32_t items, std::uint32_t pass, double before, double share) {
        std::uint32_t offset = 0;
        while (offset < items) {
            const std::uint32_t chunk = std::uint32_t(chunk_[kind]) / gpu::REF_WORKGROUP * gpu::REF_WORKGROUP;
            const std::uint32_t count = std::min<std::uint32_t>(items - offset, std::max(gpu::REF_WORKGROUP, chunk));
            const double ms = submit(kind, pipeline, pass, offset, count, items);
            chunk_[kind] = std::clamp(chunk_[kind] * std::clamp(options_.submissionTargetMs / std::max(ms, 1e-3), 0.25, 4.0),
                                      double(gpu::REF_WORKGROUP), double(1u << 24));
            offset += count;
            stats_.submissions++;
            (kind == kCamera ? stats_.cameraPaths : stats_.lightPaths) += count;
            report(before + share * double(offset) / double(items));
            if (shouldStop()) return false;
        }
        return true;
    }

    const ReferenceSetup& r_;
    const ReferenceOptions& options_;
    vk::CommandStream& stream_;
    const vk::DescriptorLayout& layout_;
    const ReferenceBuffers& buffers_;
    ReferenceStats& stats_;
    Clock::time_point start_;
    double chunk_[2] = {1024.0, 1024.0};  // work items per submission, camera and light
};

// The image from the sums: the camera paths' mean plus the photons' splats; the coverage from
// the samples the estimators cover.
ImageRGBA resolve(const ReferenceSetup& r, vk::CommandStream& stream, ReferenceBuffers& buffers,
                  double photons, ImageRGBA& coverage) {
    {
        vk::Recorder rec(stream.begin());
        hostReadBarrier(rec.commands());
        stream.submit();
    }
    std::vector<float> cameraData(r.pixels * 8);
    std::vector<std::uint32_t> splatData(r.pixels * 8);
    vk::download(stream, buffers.cameraSum, cameraData.data(), cameraData.size() * sizeof(float));
    vk::download(stream, buffers.splatSum, splatData.data(), splatData.size() * sizeof(std::uint32_t));

    ImageRGBA image(r.width, r.height);
    coverage = ImageRGBA(r.width, r.height);
    for (std::size_t i = 0; i < r.pixels; ++i) {
        float* out = &image.pixels[i * 4];
        const float samples = cameraData[i * 8 + 3];
        const float covered = samples > 0.0f ? 1.0f - cameraData[i * 8 + 4] / samples : 0.0f;
        for (int c = 0; c < 3; ++c) coverage.pixels[i * 4 + c] = covered;
        coverage.pixels[i * 4 + 3] = 1.0f;
        for (int c = 0; c < 3; ++c) {
            double value = samples > 0.0f ? double(cameraData[i * 8 + c]) / double(samples) : 0.0;
            if (photons > 0.0) {
                const double lo = splatData[i * 8 + c], hi = splatData[i * 8 + 4 + c];
                value += (hi * 4294967296.0 + lo) / r.scale / photons;
            }
            out[c] = float(value);
        }
        out[3] = 1.0f;
    }
    return image;
}

}  // namespace

ImageRGBA ReferenceRenderer::render(const Scene& scene, const ReferenceOptions& options) {
    const auto start = Clock::now();
    stats_ = {};
    const ReferenceSetup r = setUp(scene, options, context_->limits().maxStorageBufferRange);
    vk::CommandStream& stream = impl_->stream;
    ReferenceBuffers buffers = makeBuffers(*context_, stream, impl_->layout, r);
    PassLoop passes(r, options, stream, impl_->layout, buffers, stats_, start);
    passes.run(impl_->pipelines.get(CAUSTICA_SHADER(reference_camera)), impl_->pipelines.get(CAUSTICA_SHADER(reference_light)));
    ImageRGBA image = resolve(r, stream, buffers, double(stats_.lightPaths), coverage_);
    stats_.seconds = secondsSince(start);
    return image;
}

}  // namespace caustica
