// The reference renderer's host side: its descriptor set layout (the scene buffers 0-5 and its
// own buffers 12-16), the passes and their adaptive submissions, and the resolve of
// the accumulated sums into an image.
#include <caustica/reference.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

#include <caustica/evaluate.hpp>
#include <caustica/pack.hpp>
#include <caustica/vk/commands.hpp>
#include <caustica/vk/context.hpp>
#include <caustica/vk/memory.hpp>
#include <caustica/vk/pipeline.hpp>
#include <reference_shared.h>

#include "vk_struct.hpp"

#include <caustica/shaders/reference_camera.h>
#include <caustica/shaders/reference_light.h>

namespace caustica {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point start) {
    return std::chrono::duration<double>(Clock::now() - start).count();
}

constexpr std::uint32_t kSceneBindings = gpu::BINDING_MATERIALS + 1;  // 0-5
const std::uint32_t kBindings[] = {gpu::BINDING_FRAME,   gpu::BINDING_SHAPES,     gpu::BINDING_PERTURBATIONS,
                                   gpu::BINDING_NODES,   gpu::BINDING_OBJECTS,    gpu::BINDING_MATERIALS,
                                   gpu::BINDING_REF_PARAMS, gpu::BINDING_REF_CAMERA, gpu::BINDING_REF_SPLAT,
                                   gpu::BINDING_REF_VISIBLE, gpu::BINDING_REF_GRID};
static_assert(kSceneBindings == 6);

// Storage buffers only: bindings 0-5 as the sweep has them, 12-16 the reference's own.
class ReferenceLayout {
public:
    explicit ReferenceLayout(vk::Context& context) : context_(&context) {
        VkDevice device = context.device();
        std::vector<VkDescriptorSetLayoutBinding> bindings;
        for (std::uint32_t b : kBindings) {
            VkDescriptorSetLayoutBinding binding{};
            binding.binding = b;
            binding.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
            binding.descriptorCount = 1;
            binding.stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
            bindings.push_back(binding);
        }
        auto setInfo = vk::make<VkDescriptorSetLayoutCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO);
        setInfo.bindingCount = std::uint32_t(bindings.size());
        setInfo.pBindings = bindings.data();
        VkDescriptorSetLayout setLayout = VK_NULL_HANDLE;
        VK_CHECK(vkCreateDescriptorSetLayout(device, &setInfo, nullptr, &setLayout));
        setLayout_ = vk::UniqueDescriptorSetLayout(device, setLayout);
        context.name(setLayout, VK_OBJECT_TYPE_DESCRIPTOR_SET_LAYOUT, "reference set layout");

        VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(gpu::ReferencePush)};
        auto layoutInfo = vk::make<VkPipelineLayoutCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO);
        layoutInfo.setLayoutCount = 1;
        layoutInfo.pSetLayouts = &setLayout;
        layoutInfo.pushConstantRangeCount = 1;
        layoutInfo.pPushConstantRanges = &range;
        VkPipelineLayout pipelineLayout = VK_NULL_HANDLE;
        VK_CHECK(vkCreatePipelineLayout(device, &layoutInfo, nullptr, &pipelineLayout));
        pipelineLayout_ = vk::UniquePipelineLayout(device, pipelineLayout);
        context.name(pipelineLayout, VK_OBJECT_TYPE_PIPELINE_LAYOUT, "reference pipeline layout");

        VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, std::uint32_t(bindings.size())};
        auto poolInfo = vk::make<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
        poolInfo.maxSets = 1;
        poolInfo.poolSizeCount = 1;
        poolInfo.pPoolSizes = &size;
        VkDescriptorPool pool = VK_NULL_HANDLE;
        VK_CHECK(vkCreateDescriptorPool(device, &poolInfo, nullptr, &pool));
        pool_ = vk::UniqueDescriptorPool(device, pool);
        context.name(pool, VK_OBJECT_TYPE_DESCRIPTOR_POOL, "reference descriptor pool");

        auto alloc = vk::make<VkDescriptorSetAllocateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO);
        alloc.descriptorPool = pool;
        alloc.descriptorSetCount = 1;
        alloc.pSetLayouts = &setLayout;
        VK_CHECK(vkAllocateDescriptorSets(device, &alloc, &set_));
        context.name(set_, VK_OBJECT_TYPE_DESCRIPTOR_SET, "reference descriptor set");
    }

    VkPipelineLayout pipelineLayout() const noexcept { return pipelineLayout_.get(); }
    VkDescriptorSet set() const noexcept { return set_; }

    void bind(std::uint32_t binding, const vk::Buffer& buffer) {
        VkDescriptorBufferInfo info{buffer.get(), 0, VK_WHOLE_SIZE};
        auto write = vk::make<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
        write.dstSet = set_;
        write.dstBinding = binding;
        write.descriptorCount = 1;
        write.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        write.pBufferInfo = &info;
        vkUpdateDescriptorSets(context_->device(), 1, &write, 0, nullptr);
    }

private:
    vk::Context* context_;
    vk::UniqueDescriptorSetLayout setLayout_;
    vk::UniquePipelineLayout pipelineLayout_;
    vk::UniqueDescriptorPool pool_;
    VkDescriptorSet set_ = VK_NULL_HANDLE;  // freed with the pool
};

template <class T>
vk::Buffer makeStorage(vk::Context& context, vk::CommandStream& stream, const std::vector<T>& data,
                       const std::string& name) {
    const VkDeviceSize bytes = std::max<VkDeviceSize>(16, data.size() * sizeof(T));
    vk::Buffer buffer(context, bytes,
                      VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
                          VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                      vk::MemoryUse::DeviceLocal, name);
    if (!data.empty()) vk::upload(stream, buffer, data.data(), data.size() * sizeof(T));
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
    launch.origin = gpu::vec4(glm::vec3(origin), float(area));
    launch.edgeU = gpu::vec4(glm::vec3((hi.x - lo.x) * u), 0);
    launch.edgeV = gpu::vec4(glm::vec3((hi.y - lo.y) * v), 0);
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

ImageRGBA ReferenceRenderer::render(const Scene& sceneIn, const ReferenceOptions& options) {
    const auto start = Clock::now();
    stats_ = {};
    Scene scene = sceneIn;
    if (options.width > 0) scene.render.width = options.width;
    if (options.height > 0) scene.render.height = options.height;
    const int width = scene.render.width, height = scene.render.height;
    if (width <= 0 || height <= 0 || width > kMaxImageSize || height > kMaxImageSize)
        throw std::invalid_argument(fmt::format("image size {}x{} is out of range", width, height));
    if (options.spp <= 0 && options.timeSeconds <= 0.0)
        throw std::invalid_argument("the reference needs spp > 0 or a time > 0");
    if (!(options.lightPathsPerPixel >= 0.0) || options.maxDepth < 1)
        throw std::invalid_argument("lightPathsPerPixel must be >= 0 and maxDepth >= 1");

    const PackedScene packed = packScene(scene);
    for (const auto& s : packed.shapes)
        if (s.info.y > gpu::REF_MAX_PERTURBATIONS)
            throw std::invalid_argument(fmt::format("a shape has {} perturbations; the reference evaluates at most {}",
                                                    s.info.y, gpu::REF_MAX_PERTURBATIONS));
    const gpu::FrameParams frame = makeFrameParams(scene);
    const std::uint32_t lights = frame.counts.y;

    const double diagonal = glm::length(scene.bounds.max - scene.bounds.min);
    const double tanHalf = frame.eye.w, aspect = frame.right.w;
    const double pixelArea = (2.0 * tanHalf * aspect / width) * (2.0 * tanHalf / height);

    gpu::ReferenceParams params{};
    std::uint32_t flags = 0;
    if (options.lightTraceDirect) flags |= gpu::REF_FLAG_LIGHT_TRACE_DIRECT;
    params.config = gpu::uvec4(std::uint32_t(options.maxDepth), std::uint32_t(std::max(options.rouletteDepth, 1)),
                               flags, lights);
    double maxFlux = 0.0;
    for (std::uint32_t l = 0; l < lights; ++l) {
        const glm::dvec3 d(frame.lights[l].direction);
        params.launch[l] = launchRectangle(scene, d);
        const glm::dvec3 e(frame.lights[l].irradiance);
        maxFlux = std::max(maxFlux, std::max({e.x, e.y, e.z}) * double(params.launch[l].origin.w) * lights);
    }
    // Fixed point: a typical splat (a photon on a Lambertian receiver at the bounds' distance)
    // becomes about 2^20 units, far above the rounding and far below the 64-bit sums' range.
    const glm::dvec3 centre = 0.5 * (scene.bounds.min + scene.bounds.max);
    const double distance = std::max(glm::length(centre - scene.camera.eye), 1e-3 * diagonal);
    const double typical = maxFlux / (3.14159265358979 * distance * distance * pixelArea);
    double scale = typical > 0.0 && std::isfinite(typical) ? std::ldexp(1.0, 20) / typical : 1.0;
    scale = std::clamp(scale, 1e-30, 1e30);
    params.trace = gpu::vec4(float(options.searchLeaf * diagonal), float(options.surfaceOffset * diagonal),
                             float(scale), float(pixelArea));
    // Photon density estimation: the gather radius starts at photonRadius pixels at the bounds'
    // distance and shrinks as pass^(-1/6) (alpha = 2/3 of progressive photon mapping), so that
    // the bias vanishes while every pass still finds photons.
    const bool lightPassOn = options.lightPass && lights > 0 && options.lightPathsPerPixel > 0.0;
    const bool density = lightPassOn && options.cameraPass && options.photonRadius > 0.0;
    const double radius0 = options.photonRadius * distance * 2.0 * tanHalf / height;
    const std::size_t pixels = std::size_t(width) * std::size_t(height);
    // Visible points per pixel: a receiver and up to three interfaces met from inside, fewer
    // where the device's storage-buffer range does not hold them (the coverage then says so).
    const VkDeviceSize range = context_->limits().maxStorageBufferRange;
    const std::size_t fitting = std::size_t(range / (VkDeviceSize(std::max<std::size_t>(pixels, 1)) * sizeof(gpu::VisiblePoint)));
    const std::size_t slots = std::min<std::size_t>(gpu::REF_MAX_VISIBLE_SLOTS, fitting);
    if (density && slots < 2)
        throw std::invalid_argument(fmt::format(
            "the reference's visible points at {}x{} need {} bytes, the device allows {} (maxStorageBufferRange); "
            "render a smaller image or turn density estimation off (photon radius 0)",
            width, height, 2 * pixels * sizeof(gpu::VisiblePoint), range));
    std::size_t heads = 1024;
    while (density && heads < slots * pixels) heads *= 2;
    VkDeviceSize gridBytes = density ? VkDeviceSize(heads + slots * pixels) * sizeof(std::uint32_t) : 16;
    while (gridBytes > range && heads > 1024) {  // fewer heads, longer lists
        heads /= 2;
        gridBytes = VkDeviceSize(heads + slots * pixels) * sizeof(std::uint32_t);
    }
    params.grid = gpu::uvec4(density ? std::uint32_t(heads - 1) : 0u, density ? std::uint32_t(slots) : 0u, 0u, 0u);
    const VkDeviceSize visibleBytes = density ? VkDeviceSize(slots) * pixels * sizeof(gpu::VisiblePoint) : 16;
    const int eyeObject = classifyPoint(packed, scene.bounds.min, scene.bounds.max, scene.camera.eye);
    params.eye = gpu::vec4(glm::vec3(scene.camera.eye), float(eyeObject + 1));

    vk::Context& context = *context_;
    vk::CommandStream& stream = impl_->stream;
    ReferenceLayout& layout = impl_->layout;

    vk::Buffer frameBuffer = makeStorage(context, stream, std::vector<gpu::FrameParams>{frame}, "reference frame");
    vk::Buffer shapes = makeStorage(context, stream, packed.shapes, "reference shapes");
    vk::Buffer perturbations = makeStorage(context, stream, packed.perturbations, "reference perturbations");
    vk::Buffer nodes = makeStorage(context, stream, packed.nodes, "reference nodes");
    vk::Buffer objects = makeStorage(context, stream, packed.objects, "reference objects");
    vk::Buffer materials = makeStorage(context, stream, packed.materials, "reference materials");
    vk::Buffer paramBuffer = makeStorage(context, stream, std::vector<gpu::ReferenceParams>{params}, "reference params");
    const VkBufferUsageFlags accumulationUsage =
        VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
    vk::Buffer cameraSum(context, pixels * 32, accumulationUsage, vk::MemoryUse::DeviceLocal, "reference camera sums");
    vk::Buffer splatSum(context, pixels * 32, accumulationUsage, vk::MemoryUse::DeviceLocal, "reference splat sums");
    vk::Buffer visible(context, visibleBytes, accumulationUsage, vk::MemoryUse::DeviceLocal, "reference visible points");
    vk::Buffer grid(context, gridBytes, accumulationUsage, vk::MemoryUse::DeviceLocal, "reference visible-point grid");

    layout.bind(gpu::BINDING_FRAME, frameBuffer);
    layout.bind(gpu::BINDING_SHAPES, shapes);
    layout.bind(gpu::BINDING_PERTURBATIONS, perturbations);
    layout.bind(gpu::BINDING_NODES, nodes);
    layout.bind(gpu::BINDING_OBJECTS, objects);
    layout.bind(gpu::BINDING_MATERIALS, materials);
    layout.bind(gpu::BINDING_REF_PARAMS, paramBuffer);
    layout.bind(gpu::BINDING_REF_CAMERA, cameraSum);
    layout.bind(gpu::BINDING_REF_SPLAT, splatSum);
    layout.bind(gpu::BINDING_REF_VISIBLE, visible);
    layout.bind(gpu::BINDING_REF_GRID, grid);

    {
        vk::Recorder rec(stream.begin());
        vkCmdFillBuffer(rec.commands(), cameraSum.get(), 0, VK_WHOLE_SIZE, 0u);
        vkCmdFillBuffer(rec.commands(), splatSum.get(), 0, VK_WHOLE_SIZE, 0u);
        vkCmdFillBuffer(rec.commands(), visible.get(), 0, VK_WHOLE_SIZE, 0u);
        vkCmdFillBuffer(rec.commands(), grid.get(), 0, VK_WHOLE_SIZE, 0u);
        rec.transferToCompute();
        stream.submit();
    }

    VkPipeline cameraPipeline = impl_->pipelines.get(CAUSTICA_SHADER(reference_camera));
    VkPipeline lightPipeline = impl_->pipelines.get(CAUSTICA_SHADER(reference_light));

    const std::uint32_t cameraItems = std::uint32_t(pixels);
    const std::uint32_t lightItems =
        lightPassOn ? std::uint32_t(std::clamp(std::llround(double(pixels) * options.lightPathsPerPixel), 1LL,
                                               (long long)(std::numeric_limits<std::int32_t>::max())))
                    : 0u;
    const bool cameraPassOn = options.cameraPass;
    const int targetPasses = options.spp > 0 ? options.spp : 0;
    const double budget = options.timeSeconds;

    // Work items per submission, adapted to the measured time of the previous one.
    double chunk[2] = {1024.0, 1024.0};
    bool stop = false;
    auto shouldStop = [&]() {
        if (options.cancel && options.cancel->load()) {
            stats_.cancelled = true;
            return true;
        }
        return budget > 0.0 && secondsSince(start) >= budget;
    };
    auto report = [&](double passFraction) {
        if (!options.progress) return;
        ReferenceProgress p;
        p.passes = stats_.passes;
        p.targetPasses = targetPasses;
        p.elapsedSeconds = secondsSince(start);
        const double done = stats_.passes + passFraction;
        if (budget > 0.0) p.estimatedSeconds = budget;
        if (targetPasses > 0 && done > 0.0) {
            const double bySpp = p.elapsedSeconds * targetPasses / done;
            p.estimatedSeconds = budget > 0.0 ? std::min(budget, bySpp) : bySpp;
        }
        p.cameraPaths = stats_.cameraPaths;
        p.lightPaths = stats_.lightPaths;
        p.submissions = stats_.submissions;
        options.progress(p);
    };

    // Runs one pass of `pipeline` over `items` work items; false when stopped part way.
    auto runPass = [&](int kind, VkPipeline pipeline, std::uint32_t items, std::uint32_t pass, double before,
                       double share) {
        const float radius = float(radius0 * std::pow(double(pass) + 1.0, -1.0 / 6.0));
        std::uint32_t offset = 0;
        while (offset < items) {
            const std::uint32_t count = std::min<std::uint32_t>(
                items - offset, std::max<std::uint32_t>(gpu::REF_WORKGROUP,
                                                        std::uint32_t(chunk[kind]) / gpu::REF_WORKGROUP * gpu::REF_WORKGROUP));
            gpu::ReferencePush push{};
            push.pass = pass;
            push.seedLo = std::uint32_t(options.seed & 0xffffffffu);
            push.seedHi = std::uint32_t(options.seed >> 32);
            push.offset = offset;
            push.count = count;
            push.items = items;
            push.radius = radius;
            const auto t0 = Clock::now();
            vk::Recorder rec(stream.begin());
            rec.computeToCompute();  // the previous submission's sums before this one's
            // Each pass's camera paths start an empty grid of visible points.
            if (kind == 0 && offset == 0 && density) rec.rezeroForCompute(grid.get());
            rec.bindPipeline(pipeline);
            rec.bindDescriptorSet(layout.pipelineLayout(), layout.set());
            rec.push(layout.pipelineLayout(), &push, sizeof(push));
            rec.dispatchCovering(count, 1, gpu::REF_WORKGROUP, 1);
            stream.submit();
            const double ms = 1e3 * secondsSince(t0);
            chunk[kind] = std::clamp(chunk[kind] * std::clamp(options.submissionTargetMs / std::max(ms, 1e-3), 0.25, 4.0),
                                     double(gpu::REF_WORKGROUP), double(1u << 24));
            offset += count;
            stats_.submissions++;
            if (kind == 0) stats_.cameraPaths += count;
            else stats_.lightPaths += count;
            report(before + share * double(offset) / double(items));
            if (shouldStop()) return false;
        }
        return true;
    };

    for (std::uint32_t pass = 0; !stop; ++pass) {
        if (targetPasses > 0 && int(pass) >= targetPasses) break;
        if (shouldStop()) break;
        const double cameraShare = lightItems == 0 ? 1.0 : (cameraPassOn ? 0.5 : 0.0);
        if (cameraPassOn && !runPass(0, cameraPipeline, cameraItems, pass, 0.0, cameraShare)) stop = true;
        if (!stop && lightItems > 0 && !runPass(1, lightPipeline, lightItems, pass, cameraShare, 1.0 - cameraShare))
            stop = true;
        if (!stop) stats_.passes++;
    }

    {
        vk::Recorder rec(stream.begin());
        hostReadBarrier(rec.commands());
        stream.submit();
    }
    std::vector<float> cameraData(pixels * 8);
    std::vector<std::uint32_t> splatData(pixels * 8);
    vk::download(stream, cameraSum, cameraData.data(), cameraData.size() * sizeof(float));
    vk::download(stream, splatSum, splatData.data(), splatData.size() * sizeof(std::uint32_t));

    ImageRGBA image(width, height);
    coverage_ = ImageRGBA(width, height);
    const double photons = double(stats_.lightPaths);
    for (std::size_t i = 0; i < pixels; ++i) {
        float* out = &image.pixels[i * 4];
        const float samples = cameraData[i * 8 + 3];
        const float covered = samples > 0.0f ? 1.0f - cameraData[i * 8 + 4] / samples : 0.0f;
        for (int c = 0; c < 3; ++c) coverage_.pixels[i * 4 + c] = covered;
        coverage_.pixels[i * 4 + 3] = 1.0f;
        for (int c = 0; c < 3; ++c) {
            double value = samples > 0.0f ? double(cameraData[i * 8 + c]) / double(samples) : 0.0;
            if (photons > 0.0) {
                const double lo = splatData[i * 8 + c], hi = splatData[i * 8 + 4 + c];
                value += (hi * 4294967296.0 + lo) / scale / photons;
            }
            out[c] = float(value);
        }
        out[3] = 1.0f;
    }
    stats_.seconds = secondsSince(start);
    return image;
}

}  // namespace caustica
