// The plane sweep (docs: method.md section 3): per plane a light pass for every light, a
// barrier, the view pass, a barrier; light images ping-pong between two layers per light.
#include <caustica/renderer.hpp>
#include "vk_struct.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include <caustica/features.hpp>
#include <caustica/sweep/plan.hpp>
#include <caustica/vk/commands.hpp>
#include <caustica/vk/context.hpp>
#include <caustica/vk/memory.hpp>
#include <caustica/vk/pipeline.hpp>

#include <caustica/shaders/bench_probe.h>
#include <caustica/shaders/light_classify.h>
#include <caustica/shaders/light_init.h>
#include <caustica/shaders/light_resolve.h>
#include <caustica/shaders/light_splat.h>
#include <caustica/shaders/light_step.h>
#include <caustica/shaders/light_straight.h>
#include <caustica/shaders/view_answer.h>
#include <caustica/shaders/view_finish.h>
#include <caustica/shaders/view_init.h>
#include <caustica/shaders/view_records_scatter.h>
#include <caustica/shaders/view_records_sort.h>
#include <caustica/shaders/view_step.h>
#include <caustica/shaders/view_trace.h>

namespace caustica {

namespace {

constexpr std::uint64_t kTexel = vk::Image::kTexelBytes;
constexpr std::uint64_t kMinBuffer = 16;  // empty arrays still bind a valid buffer

template <class T>
std::uint64_t arrayBytes(const std::vector<T>& v) {
    return std::max<std::uint64_t>(kMinBuffer, std::uint64_t(v.size()) * sizeof(T));
}

std::string gib(std::uint64_t bytes) { return fmt::format("{:.2f} GiB", double(bytes) / double(1ull << 30)); }

// Most planes one submission may hold, and the timestamps per-pass timing needs for them: one at
// the start, one after the initialisation's light and view parts, two per plane, one at the end.
constexpr int kMaxPlanesPerSubmission = 4096;
constexpr std::uint32_t kPassQueries = 2 * kMaxPlanesPerSubmission + 4;

}  // namespace

SweepSize sweepSize(const gpu::FrameParams& frame, const PackedScene& packed) {
    SweepSize s;
    s.width = frame.image.x;
    s.height = frame.image.y;
    s.lightWidth = frame.image.z;
    s.lightHeight = frame.image.w;
    s.lights = frame.counts.y;
    s.planes = std::uint32_t(std::max(1.0f, std::round(frame.sweep.z)));
    s.lightRays = frame.shading.w == float(gpu::LIGHT_SPLAT);
    // Deposits with the forward transport, where the lights make them (makeFrameParams: the
    // scene's `deposits` and a grid fine enough for the bounds).
    bool deposits = false;
    for (std::uint32_t l = 0; l < s.lights; ++l) deposits = deposits || frame.lights[l].direction.w > 0.5f;
    s.receiverSlots = s.lightRays && deposits ? packed.receiverSlots : 0u;
    s.bufferBytes[gpu::BINDING_FRAME] = sizeof(gpu::FrameParams);
    s.bufferBytes[gpu::BINDING_SHAPES] = arrayBytes(packed.shapes);
    s.bufferBytes[gpu::BINDING_PERTURBATIONS] = arrayBytes(packed.perturbations);
    s.bufferBytes[gpu::BINDING_NODES] = arrayBytes(packed.nodes);
    s.bufferBytes[gpu::BINDING_OBJECTS] = arrayBytes(packed.objects);
    s.bufferBytes[gpu::BINDING_MATERIALS] = arrayBytes(packed.materials);
    return s;
}

// The splat targets of the forward light transport and the receivers' deposits:
// LIGHT_FLUX_CHANNELS floats per texel, light and (1 + receiver slots).
static VkDeviceSize lightFluxBytes(const SweepSize& s) {
    return gpu::LIGHT_FLUX_HEADER * sizeof(float) + VkDeviceSize(gpu::LIGHT_FLUX_CHANNELS) * sizeof(float) *
                                                        s.lightWidth * s.lightHeight * std::max<std::uint32_t>(1, s.lights) *
                                                        (1 + s.receiverSlots);
}

// The forward transport's light rays on one plane: one per texel and light (two such buffers, for
// even and odd planes; the backward transport binds token buffers).
static VkDeviceSize lightRayBytes(const SweepSize& s) {
    if (!s.lightRays) return sizeof(gpu::vec4);
    return VkDeviceSize(gpu::LIGHT_RAY_VEC4S) * sizeof(gpu::vec4) * s.lightWidth * s.lightHeight *
           std::max<std::uint32_t>(1, s.lights);
}

// The view rays' light records: VIEW_RECORD_VEC4S vec4s per record, a pool of `viewRecords`.
static VkDeviceSize viewRecordBytes(const SweepSize& s) {
    return std::max<VkDeviceSize>(kMinBuffer, VkDeviceSize(gpu::VIEW_RECORD_VEC4S) * sizeof(gpu::vec4) * s.viewRecords);
}
// Their index: the header, three words per plane, a list head per pixel, a link and a sorted
// slot per record.
static VkDeviceSize recordIndexBytes(const SweepSize& s) {
    const std::uint64_t pixels = s.viewRecords > 0 ? std::uint64_t(s.width) * s.height : 0;
    return sizeof(std::uint32_t) * (gpu::RECORD_INDEX_HEADER + 3ull * s.planes + pixels + 2ull * s.viewRecords);
}
// The light queues (light_classify.comp): a count per light, plane and queue, and per light and
// queue a ray id per texel of the grid (the forward transport only); and their indirect dispatches.
static VkDeviceSize lightQueueBytes(const SweepSize& s) {
    if (!s.lightRays) return kMinBuffer;
    const std::uint64_t lights = std::max<std::uint32_t>(1, s.lights);
    return sizeof(std::uint32_t) * gpu::LIGHT_QUEUES * lights *
           (std::uint64_t(std::max(1u, s.planes)) + std::uint64_t(s.lightWidth) * s.lightHeight);
}
static VkDeviceSize lightQueueDispatchBytes(const SweepSize& s) {
    return 3ull * sizeof(std::uint32_t) * gpu::LIGHT_QUEUES * std::max<std::uint32_t>(1, s.lights) * std::max(1u, s.planes);
}

// One indirect dispatch (x, y, z) per plane.
static VkDeviceSize recordDispatchBytes(const SweepSize& s) { return 3ull * sizeof(std::uint32_t) * std::max(1u, s.planes); }

static bool isTransparentObject(const PackedScene& packed, const gpu::GpuObject& o) {
    return packed.materials[o.info.z].absorption.w > 0.0f;
}

// Whether some receiver (opaque object) looks some light up on the planes: a light without
// deposits, or a receiver beyond the deposit slots.
static bool receiversLookLightUp(const gpu::FrameParams& frame, const PackedScene& packed, const SweepSize& s) {
    bool every = true;  // every light deposits
    for (std::uint32_t l = 0; l < s.lights; ++l) every = every && frame.lights[l].direction.w > 0.5f && s.receiverSlots > 0;
    for (const gpu::GpuObject& o : packed.objects)
        if (!isTransparentObject(packed, o) && (!every || o.info.w == 0 || o.info.w > s.receiverSlots)) return true;
    return false;
}

// The pool of light records: where the view rays look some light up (a highlight on a
// transparent object, a receiver that looks the light up), VIEW_RECORDS_PER_PIXEL per pixel, as
// many as one storage buffer holds on the device (`maxRange`); none otherwise.
static std::uint32_t viewRecordPool(const gpu::FrameParams& frame, const PackedScene& packed, const SweepSize& s,
                                    VkDeviceSize maxRange) {
    if (s.lights == 0) return 0;
    const bool glass = std::any_of(packed.objects.begin(), packed.objects.end(),
                                   [&](const gpu::GpuObject& o) { return isTransparentObject(packed, o); });
    if (!glass && !receiversLookLightUp(frame, packed, s)) return 0;
    const std::uint64_t wanted = std::uint64_t(gpu::VIEW_RECORDS_PER_PIXEL) * s.width * s.height;
    const std::uint64_t fits = maxRange / (gpu::VIEW_RECORD_VEC4S * sizeof(gpu::vec4));
    return std::uint32_t(std::min<std::uint64_t>({wanted, fits, 0xFFFFFFFFull / 4}));
}

MemoryEstimate estimateMemory(const SweepSize& s) {
    MemoryEstimate m;
    const std::uint64_t pixels = std::uint64_t(s.width) * s.height;
    const std::uint64_t lightLayers = 2ull * std::max<std::uint32_t>(1, s.lights);
    m.viewImages = 4 * pixels * kTexel;
    m.lightImages = 2 * std::uint64_t(s.lightWidth) * s.lightHeight * lightLayers * kTexel;
    for (auto b : s.bufferBytes) m.buffers += b;
    m.readback = pixels * kTexel;
    m.viewRecords = viewRecordBytes(s) + recordIndexBytes(s) + recordDispatchBytes(s);
    m.buffers += lightFluxBytes(s) + 2 * lightRayBytes(s) + m.viewRecords + lightQueueBytes(s) + lightQueueDispatchBytes(s);
    return m;
}

static std::string bigSideOf(const SweepSize& s) { return s.width >= s.height ? "width" : "height"; }

void checkResources(const vk::Context& context, const SweepSize& s) {
    const VkPhysicalDeviceLimits& limits = context.limits();
    const std::string device = context.deviceInfo().name;
    const std::uint32_t maxDim = limits.maxImageDimension2D;
    const char* howTo = "(--set KEY=VALUE on the command line, or the scene's render block)";

    if (s.width == 0 || s.height == 0)
        throw ResourceError(s.width == 0 ? "width" : "height", "the image is empty: width and height must be positive");
    if (s.width > maxDim)
        throw ResourceError("width", fmt::format("image width {} exceeds {}'s maxImageDimension2D ({}); lower `width` {}",
                                                 s.width, device, maxDim, howTo));
    if (s.height > maxDim)
        throw ResourceError("height", fmt::format("image height {} exceeds {}'s maxImageDimension2D ({}); lower `height` {}",
                                                  s.height, device, maxDim, howTo));
    if (s.lightWidth > maxDim || s.lightHeight > maxDim)
        throw ResourceError("light_scale",
                            fmt::format("light grid {}x{} exceeds {}'s maxImageDimension2D ({}); lower `light_scale` {}",
                                        s.lightWidth, s.lightHeight, device, maxDim, howTo));
    const std::uint32_t layers = 2 * std::max<std::uint32_t>(1, s.lights);
    if (layers > limits.maxImageArrayLayers)
        throw ResourceError("lights", fmt::format("{} lights need {} image layers, {} allows {}; use fewer lights",
                                                  s.lights, layers, device, limits.maxImageArrayLayers));
    static const char* bufferSetting[6] = {"scene", "objects", "perturbations", "objects", "objects", "materials"};
    for (int b = 0; b < 6; ++b)
        if (s.bufferBytes[b] > limits.maxStorageBufferRange)
            throw ResourceError(bufferSetting[b],
                                fmt::format("storage buffer {} needs {} bytes, {} allows {} (maxStorageBufferRange); "
                                            "simplify the scene",
                                            b, s.bufferBytes[b], device, limits.maxStorageBufferRange));
    if (viewRecordBytes(s) > limits.maxStorageBufferRange || recordIndexBytes(s) > limits.maxStorageBufferRange)
        throw ResourceError(bigSideOf(s),
                            fmt::format("the view rays' light records of a {}x{} image need {} bytes, {} allows {} "
                                        "(maxStorageBufferRange); lower `{}` {}",
                                        s.width, s.height, viewRecordBytes(s), device, limits.maxStorageBufferRange,
                                        bigSideOf(s), howTo));
    for (const auto& [name, bytes] : {std::pair{"light flux", lightFluxBytes(s)}, std::pair{"light rays", lightRayBytes(s)}})
        if (bytes > limits.maxStorageBufferRange)
            throw ResourceError("light_scale",
                                fmt::format("the {} buffer of a {}x{} light grid for {} light(s) needs {} bytes, {} allows "
                                            "{} (maxStorageBufferRange); lower `light_scale` {}",
                                            name, s.lightWidth, s.lightHeight, s.lights, bytes, device,
                                            limits.maxStorageBufferRange, howTo));

    const std::string bigSide = bigSideOf(s);
    const std::uint64_t viewImage = std::uint64_t(s.width) * s.height * kTexel;
    const std::uint64_t lightImage = std::uint64_t(s.lightWidth) * s.lightHeight * layers * kTexel;
    const std::uint64_t maxAlloc = context.maxMemoryAllocationSize();
    if (maxAlloc > 0 && viewImage > maxAlloc)
        throw ResourceError(bigSide, fmt::format("one view image of {}x{} needs {}, more than {}'s largest allocation ({}); "
                                                 "lower `{}` {}",
                                                 s.width, s.height, gib(viewImage), device, gib(maxAlloc), bigSide, howTo));
    if (maxAlloc > 0 && lightImage > maxAlloc)
        throw ResourceError("light_scale",
                            fmt::format("one light image of {}x{}x{} needs {}, more than {}'s largest allocation ({}); "
                                        "lower `light_scale` {}",
                                        s.lightWidth, s.lightHeight, layers, gib(lightImage), device, gib(maxAlloc), howTo));

    // Memory per heap: device-local for images and buffers, the readback heap for the copy (the
    // same heap on devices with unified memory).
    const MemoryEstimate m = estimateMemory(s);
    const auto& memory = context.memoryProperties();
    const std::uint32_t deviceType = vk::Allocator::chooseMemoryType(memory, ~0u, vk::MemoryUse::DeviceLocal);
    const std::uint32_t readbackType = vk::Allocator::chooseMemoryType(memory, ~0u, vk::MemoryUse::Readback);
    const std::uint32_t deviceHeap = memory.memoryTypes[deviceType].heapIndex;
    const std::uint32_t readbackHeap = memory.memoryTypes[readbackType].heapIndex;
    std::uint64_t onDeviceHeap = m.deviceBytes() + (deviceHeap == readbackHeap ? m.readback : 0);
    const double usable = 0.9;  // leave room for the driver and other programs
    const auto budget = std::uint64_t(usable * double(context.heapBudget(deviceHeap)));
    if (onDeviceHeap > budget) {
        const std::string setting = m.viewImages >= m.lightImages ? bigSide : "light_scale";
        throw ResourceError(setting,
                            fmt::format("the sweep needs {} (view images {}, light images {}, buffers {}), but {} has "
                                        "{} available in memory heap {}; lower `{}` {}",
                                        gib(onDeviceHeap), gib(m.viewImages), gib(m.lightImages), gib(m.buffers), device,
                                        gib(budget), deviceHeap, setting, howTo));
    }
    if (readbackHeap != deviceHeap) {
        const auto readBudget = std::uint64_t(usable * double(context.heapBudget(readbackHeap)));
        if (m.readback > readBudget)
            throw ResourceError(bigSide, fmt::format("the readback of the image needs {}, host-visible heap {} has {}; "
                                                     "lower `{}` {}",
                                                     gib(m.readback), readbackHeap, gib(readBudget), bigSide, howTo));
    }
}

std::string fitReceiverDeposits(const vk::Context& context, SweepSize& size) {
    if (size.receiverSlots == 0) return {};
    try {
        checkResources(context, size);
        return {};
    } catch (const ResourceError& e) {
        size.receiverSlots = 0;
        return e.what();
    }
}

// ---------------------------------------------------------------------------------------------

struct Renderer::Impl {
    vk::Context& context;
    vk::SweepLayout layout;
    vk::PipelineCache pipelines;
    vk::CommandStream stream;
    vk::UniqueQueryPool queries;

    // Kept across renders while the sizes stay the same.
    std::optional<vk::Image> lightIntensity, lightDirection;
    std::optional<vk::Image> viewPosition, viewDirection, viewRadiance, viewThroughput;
    std::array<std::optional<vk::Buffer>, 6> buffers;
    std::optional<vk::Buffer> readback;
    std::optional<vk::Buffer> lightFlux, lightRaysEven, lightRaysOdd;
    std::optional<vk::Buffer> ledgerReadback;  // the light flux buffer's ledger, read after the sweep
    std::optional<vk::Buffer> viewRecords, recordIndex, recordDispatch;
    std::optional<vk::Buffer> recordReadback;  // the record index's header, read after the sweep
    std::optional<vk::Buffer> lightPlan;       // the texels stepped per light and plane (light_straight.comp)
    std::optional<vk::Buffer> lightQueue, lightQueueDispatch;
    // The scene's arrays as uniform buffers of fixed capacity (BINDING_SHAPES_UBO..), made once.
    std::array<std::optional<vk::Buffer>, 5> sceneUniforms;
    vk::UniqueQueryPool passQueries;  // created on the first render with passTimings

    explicit Impl(vk::Context& c)
        : context(c), layout(c), pipelines(c, layout.pipelineLayout()), stream(c, "sweep commands") {
        if (c.timestampsSupported()) {
            auto info = vk::make<VkQueryPoolCreateInfo>(VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO);
            info.queryType = VK_QUERY_TYPE_TIMESTAMP;
            info.queryCount = 2;
            VkQueryPool pool = VK_NULL_HANDLE;
            VK_CHECK(vkCreateQueryPool(c.device(), &info, nullptr, &pool));
            queries = vk::UniqueQueryPool(c.device(), pool);
            c.name(pool, VK_OBJECT_TYPE_QUERY_POOL, "sweep timestamps");
        }
    }

    // (Re)creates the device-local storage buffer of `binding` where its size is not `bytes`, and
    // binds it.
    void ensureBuffer(std::optional<vk::Buffer>& buffer, std::uint32_t binding, VkDeviceSize bytes,
                      VkBufferUsageFlags extraUsage, const char* name) {
        if (buffer && buffer->size() == bytes) return;
        buffer.reset();
        buffer.emplace(context, bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | extraUsage, vk::MemoryUse::DeviceLocal, name);
        layout.bind(binding, *buffer);
    }

    void ensureResources(const SweepSize& s) {
        const std::uint32_t layers = 2 * std::max<std::uint32_t>(1, s.lights);
        if (!lightIntensity || lightIntensity->width() != s.lightWidth || lightIntensity->height() != s.lightHeight ||
            lightIntensity->layers() != layers) {
            lightIntensity.reset();
            lightDirection.reset();
            lightIntensity.emplace(context, s.lightWidth, s.lightHeight, layers, true, "light intensity");
            lightDirection.emplace(context, s.lightWidth, s.lightHeight, layers, true, "light direction");
            layout.bind(gpu::BINDING_LIGHT_INTENSITY, *lightIntensity);
            layout.bind(gpu::BINDING_LIGHT_DIRECTION, *lightDirection);
        }
        constexpr VkBufferUsageFlags copied = VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
        constexpr VkBufferUsageFlags indirect = VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT;
        ensureBuffer(lightFlux, gpu::BINDING_LIGHT_FLUX, lightFluxBytes(s), copied, "light flux");
        if (!ledgerReadback)
            ledgerReadback.emplace(context, gpu::LIGHT_FLUX_HEADER * sizeof(float), VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                   vk::MemoryUse::Readback, "light ledger readback");
        if (!lightRaysEven || lightRaysEven->size() != lightRayBytes(s)) {
            lightRaysEven.reset();
            lightRaysOdd.reset();
            lightRaysEven.emplace(context, lightRayBytes(s), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::MemoryUse::DeviceLocal,
                                  "light rays, even planes");
            lightRaysOdd.emplace(context, lightRayBytes(s), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::MemoryUse::DeviceLocal,
                                 "light rays, odd planes");
            layout.bind(gpu::BINDING_LIGHT_RAYS, *lightRaysEven);
            layout.bind(gpu::BINDING_LIGHT_RAYS_ODD, *lightRaysOdd);
        }
        ensureBuffer(viewRecords, gpu::BINDING_VIEW_RECORDS, viewRecordBytes(s), 0, "view light records");
        ensureBuffer(recordIndex, gpu::BINDING_RECORD_INDEX, recordIndexBytes(s), copied, "view record index");
        ensureBuffer(recordDispatch, gpu::BINDING_RECORD_DISPATCH, recordDispatchBytes(s), indirect, "view record dispatches");
        ensureBuffer(lightQueue, gpu::BINDING_LIGHT_QUEUE, lightQueueBytes(s), copied, "light queues");
        ensureBuffer(lightQueueDispatch, gpu::BINDING_LIGHT_QUEUE_DISPATCH, lightQueueDispatchBytes(s),
                     indirect | VK_BUFFER_USAGE_TRANSFER_DST_BIT, "light queue dispatches");
        if (!recordReadback)
            recordReadback.emplace(context, gpu::RECORD_INDEX_HEADER * sizeof(std::uint32_t), VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                   vk::MemoryUse::Readback, "view record header readback");
        if (!viewPosition || viewPosition->width() != s.width || viewPosition->height() != s.height) {
            viewPosition.reset();
            viewDirection.reset();
            viewRadiance.reset();
            viewThroughput.reset();
            readback.reset();
            viewPosition.emplace(context, s.width, s.height, 1, false, "view position");
            viewDirection.emplace(context, s.width, s.height, 1, false, "view direction");
            viewRadiance.emplace(context, s.width, s.height, 1, false, "view radiance");
            viewThroughput.emplace(context, s.width, s.height, 1, false, "view throughput");
            readback.emplace(context, VkDeviceSize(s.width) * s.height * kTexel, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                             vk::MemoryUse::Readback, "radiance readback");
            layout.bind(gpu::BINDING_VIEW_POSITION, *viewPosition);
            layout.bind(gpu::BINDING_VIEW_DIRECTION, *viewDirection);
            layout.bind(gpu::BINDING_VIEW_RADIANCE, *viewRadiance);
            layout.bind(gpu::BINDING_VIEW_THROUGHPUT, *viewThroughput);
        }
        static const char* names[6] = {"frame params", "shapes", "perturbations", "nodes", "objects", "materials"};
        for (int b = 0; b < 6; ++b) {
            if (buffers[b] && buffers[b]->size() >= s.bufferBytes[b]) continue;
            buffers[b].reset();
            // Grow with headroom so that editing a scene rarely reallocates.
            // The headroom stays within maxStorageBufferRange, since the whole buffer is bound.
            const VkDeviceSize limit = context.limits().maxStorageBufferRange;
            const VkDeviceSize size =
                b == 0 ? s.bufferBytes[b] : std::max<VkDeviceSize>(s.bufferBytes[b], std::min(limit, 2 * s.bufferBytes[b]));
            const VkBufferUsageFlags usage = b == gpu::BINDING_FRAME ? VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT : VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
            buffers[b].emplace(context, size, usage | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                               vk::MemoryUse::DeviceLocal, names[b]);
            layout.bind(std::uint32_t(b), *buffers[b]);
        }
    }

    // Uploads the stepped texels of every light and plane (a token where there are none).
    void uploadLightPlan(const SweepPlan& plan) {
        std::vector<gpu::uvec4> stepped;
        if (plan.straightLight)
            for (const LightPlan& lp : plan.lights)
                for (const TexelRect& t : lp.stepped) stepped.push_back(t.corners());
        if (stepped.empty()) stepped.emplace_back(0u);
        const VkDeviceSize bytes = stepped.size() * sizeof(gpu::uvec4);
        if (!lightPlan || lightPlan->size() < bytes) {
            lightPlan.reset();
            lightPlan.emplace(context, bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                              vk::MemoryUse::DeviceLocal, "light plan");
            layout.bind(gpu::BINDING_LIGHT_PLAN, *lightPlan);
        }
        vk::upload(stream, *lightPlan, stepped.data(), bytes);
    }

    void ensurePassQueries() {
        if (passQueries) return;
        auto info = vk::make<VkQueryPoolCreateInfo>(VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO);
        info.queryType = VK_QUERY_TYPE_TIMESTAMP;
        info.queryCount = kPassQueries;
        VkQueryPool pool = VK_NULL_HANDLE;
        VK_CHECK(vkCreateQueryPool(context.device(), &info, nullptr, &pool));
        passQueries = vk::UniqueQueryPool(context.device(), pool);
        context.name(pool, VK_OBJECT_TYPE_QUERY_POOL, "sweep pass timestamps");
    }

    // Capacities of the scene's uniform buffers, bytes, per array (shapes .. materials).
    static constexpr std::array<VkDeviceSize, 5> kSceneUniformBytes{
        gpu::SCENE_UBO_SHAPES * sizeof(gpu::GpuShape), gpu::SCENE_UBO_PERTURBATIONS * sizeof(gpu::GpuPerturbation),
        gpu::SCENE_UBO_NODES * sizeof(gpu::GpuNode), gpu::SCENE_UBO_OBJECTS * sizeof(gpu::GpuObject),
        gpu::SCENE_UBO_MATERIALS * sizeof(gpu::GpuMaterial)};

    // Whether the scene fits its uniform buffers (SPEC_SCENE_IN_UBO).
    static bool fitsSceneUniforms(const PackedScene& packed) {
        return packed.shapes.size() <= gpu::SCENE_UBO_SHAPES && packed.perturbations.size() <= gpu::SCENE_UBO_PERTURBATIONS &&
               packed.nodes.size() <= gpu::SCENE_UBO_NODES && packed.objects.size() <= gpu::SCENE_UBO_OBJECTS &&
               packed.materials.size() <= gpu::SCENE_UBO_MATERIALS;
    }

    template <class T>
    void uploadUniforms(std::size_t index, const std::vector<T>& data) {
        if (!sceneUniforms[index]) {
            static const char* names[5] = {"shape uniforms", "perturbation uniforms", "node uniforms", "object uniforms",
                                           "material uniforms"};
            sceneUniforms[index].emplace(context, kSceneUniformBytes[index],
                                         VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                         vk::MemoryUse::DeviceLocal, names[index]);
            layout.bind(gpu::BINDING_SHAPES_UBO + std::uint32_t(index), *sceneUniforms[index]);
        }
        if (!data.empty()) vk::upload(stream, *sceneUniforms[index], data.data(), data.size() * sizeof(T));
    }

    void uploadScene(const gpu::FrameParams& frame, const PackedScene& packed) {
        // The uniform copies where the scene fits them (their buffers are bound in any case).
        const bool fits = fitsSceneUniforms(packed);
        uploadUniforms(0, fits ? packed.shapes : std::vector<gpu::GpuShape>{});
        uploadUniforms(1, fits ? packed.perturbations : std::vector<gpu::GpuPerturbation>{});
        uploadUniforms(2, fits ? packed.nodes : std::vector<gpu::GpuNode>{});
        uploadUniforms(3, fits ? packed.objects : std::vector<gpu::GpuObject>{});
        uploadUniforms(4, fits ? packed.materials : std::vector<gpu::GpuMaterial>{});
        vk::upload(stream, *buffers[gpu::BINDING_FRAME], &frame, sizeof frame);
        uploadArray(gpu::BINDING_SHAPES, packed.shapes);
        uploadArray(gpu::BINDING_PERTURBATIONS, packed.perturbations);
        uploadArray(gpu::BINDING_NODES, packed.nodes);
        uploadArray(gpu::BINDING_OBJECTS, packed.objects);
        uploadArray(gpu::BINDING_MATERIALS, packed.materials);
    }

    // The GPU time between the two timestamps of `queries`, in nanoseconds.
    double elapsedNs() const {
        std::array<std::uint64_t, 2> ticks{};
        VK_CHECK(vkGetQueryPoolResults(context.device(), queries.get(), 0, 2, sizeof ticks, ticks.data(),
                                       sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
        const std::uint64_t mask =
            context.timestampValidBits() >= 64 ? ~0ull : ((1ull << context.timestampValidBits()) - 1);
        const std::uint64_t delta = ((ticks[1] & mask) - (ticks[0] & mask)) & mask;
        return double(delta) * context.timestampPeriodNs();
    }

    template <class T>
    void uploadArray(std::uint32_t binding, const std::vector<T>& data) {
        if (data.empty()) {
            const std::array<std::uint8_t, kMinBuffer> zeros{};
            vk::upload(stream, *buffers[binding], zeros.data(), zeros.size());
        } else {
            vk::upload(stream, *buffers[binding], data.data(), data.size() * sizeof(T));
        }
    }
};

Renderer::Renderer(vk::Context& context) : context_(&context), impl_(std::make_unique<Impl>(context)) {}
// A render interrupted by an exception (a timeout, say) may leave work in flight: wait for it
// before the images and buffers it uses are destroyed.
Renderer::~Renderer() {
    if (context_ && context_->device()) vkDeviceWaitIdle(context_->device());
}

ProbeResult Renderer::probe(const Scene& scene) {
    Impl& r = *impl_;
    const PackedScene packed = packScene(scene);
    const gpu::FrameParams frame = makeFrameParams(scene);
    SweepSize size = sweepSize(frame, packed);
    size.receiverSlots = 0;
    checkResources(*context_, size);
    r.ensureResources(size);
    r.uploadScene(frame, packed);
    vk::SpecConstants constants = specializationConstants(deriveFeatures(scene));
    if (Impl::fitsSceneUniforms(packed)) constants.set(gpu::SPEC_SCENE_IN_UBO, true);
    const VkPipeline pipeline = r.pipelines.get(CAUSTICA_SHADER(bench_probe), constants);
    const SweepPlan plan = planSweep(frame, packed, SweepSkips{}, false, false);
    ProbeResult result;
    result.firstPlane = plan.firstPlane;
    result.lastPlane = plan.lastPlane;
    // The object evaluated: the first transparent one (the method's costly case), or the first.
    std::uint32_t object = 0;
    for (std::uint32_t o = 0; o < packed.objects.size(); ++o)
        if (isTransparentObject(packed, packed.objects[o])) {
            object = o;
            break;
        }
    vk::Recorder rec(r.stream.begin());
    const VkImage radiance = r.viewRadiance->get();
    rec.imagesToGeneral({&radiance, 1});
    if (r.queries) {
        vkCmdResetQueryPool(rec.commands(), r.queries.get(), 0, 2);
        vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT, r.queries.get(), 0);
    }
    rec.bindDescriptorSet(r.layout.pipelineLayout(), r.layout.set());
    rec.bindPipeline(pipeline);
    gpu::SweepPush push{};
    push.light = object;
    push.resolved = gpu::uvec4(std::uint32_t(plan.firstPlane), std::uint32_t(std::max(plan.firstPlane - 1, plan.lastPlane)), 0, 0);
    rec.push(r.layout.pipelineLayout(), &push, sizeof push);
    rec.dispatchCovering(size.width, size.height, gpu::WORKGROUP_X, gpu::WORKGROUP_Y);
    if (r.queries) vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT, r.queries.get(), 1);
    r.stream.submit();
    if (r.queries) result.gpuMs = r.elapsedNs() * 1e-6;
    return result;
}

RenderResult Renderer::render(const Scene& scene, const RenderOptions& options) {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    Impl& r = *impl_;
    vk::Context& ctx = *context_;

    const PackedScene packed = packScene(scene);
    gpu::FrameParams frame = makeFrameParams(scene);
    // Without float atomic adds the splat transport cannot run: the paper's gather takes over.
    if (frame.shading.w == float(gpu::LIGHT_SPLAT) && !ctx.atomicFloatAddSupported())
        frame.shading.w = float(gpu::LIGHT_GATHER);
    SweepSize size = sweepSize(frame, packed);
    // Receivers (the first gpu::MAX_RECEIVER_SLOTS opaque objects) are lit by the flux the light
    // rays deposit on them where the deposits fit; otherwise they look the light up.
    const std::string depositsLeftOut = fitReceiverDeposits(ctx, size);
    frame.counts.z = size.receiverSlots;
    // The view rays leave records where they need the light (not with the per-plane oracle,
    // which looks it up on its plane).
    size.viewRecords = options.perPlaneView ? 0u : viewRecordPool(frame, packed, size, ctx.limits().maxStorageBufferRange);
    frame.counts.w = size.viewRecords;
    checkResources(ctx, size);  // before anything is allocated

    RenderResult result;
    result.receiverSlots = size.receiverSlots;
    result.depositsLeftOut = depositsLeftOut;
    result.memory = estimateMemory(size);
    result.planes = int(size.planes);

    r.ensureResources(size);
    r.uploadScene(frame, packed);

    // Specialization: the scene's features as constants (unset ones keep the general defaults).
    vk::SpecConstants constants;
    if (options.specialize) {
        constants = specializationConstants(deriveFeatures(scene));
        if (Impl::fitsSceneUniforms(packed)) constants.set(gpu::SPEC_SCENE_IN_UBO, true);
    }
    if (options.skipEmptyPixels) constants.set(gpu::SPEC_SKIP_EMPTY_PIXELS, true);
    result.specialization = constants.key();

    const VkPipeline lightInit = r.pipelines.get(CAUSTICA_SHADER(light_init), constants);
    const bool splat = frame.shading.w == float(gpu::LIGHT_SPLAT);
    const VkPipeline lightStep = splat ? VK_NULL_HANDLE : r.pipelines.get(CAUSTICA_SHADER(light_step), constants);
    const VkPipeline lightClassify = splat ? r.pipelines.get(CAUSTICA_SHADER(light_classify), constants) : VK_NULL_HANDLE;
    // One light_splat pipeline per queue, each with only the code its rays need.
    std::array<VkPipeline, gpu::LIGHT_QUEUES> lightSplat{};
    for (std::uint32_t q = 0; q < gpu::LIGHT_QUEUES && splat; ++q) {
        vk::SpecConstants queue = constants;
        if (q != gpu::LIGHT_QUEUE_MEDIA) queue.set(gpu::SPEC_LIGHT_QUEUE, q);
        lightSplat[q] = r.pipelines.get(CAUSTICA_SHADER(light_splat), queue);
    }
    const VkPipeline lightResolve = splat ? r.pipelines.get(CAUSTICA_SHADER(light_resolve), constants) : VK_NULL_HANDLE;
    const VkPipeline lightStraight = splat ? r.pipelines.get(CAUSTICA_SHADER(light_straight), constants) : VK_NULL_HANDLE;
    const bool perPlaneView = options.perPlaneView;
    const bool records = size.viewRecords > 0;
    const VkPipeline viewInit = perPlaneView ? r.pipelines.get(CAUSTICA_SHADER(view_init), constants) : VK_NULL_HANDLE;
    const VkPipeline viewStep = perPlaneView ? r.pipelines.get(CAUSTICA_SHADER(view_step), constants) : VK_NULL_HANDLE;
    const VkPipeline viewTrace = perPlaneView ? VK_NULL_HANDLE : r.pipelines.get(CAUSTICA_SHADER(view_trace), constants);
    const VkPipeline recordsSort = records ? r.pipelines.get(CAUSTICA_SHADER(view_records_sort), constants) : VK_NULL_HANDLE;
    const VkPipeline recordsScatter =
        records ? r.pipelines.get(CAUSTICA_SHADER(view_records_scatter), constants) : VK_NULL_HANDLE;
    const VkPipeline viewAnswer = records ? r.pipelines.get(CAUSTICA_SHADER(view_answer), constants) : VK_NULL_HANDLE;
    const VkPipeline viewFinish = r.pipelines.get(CAUSTICA_SHADER(view_finish), constants);
    const VkPipelineLayout pipelineLayout = r.layout.pipelineLayout();

    const int planes = int(size.planes);
    SweepSkips skips;
    skips.emptyPlanes = options.skipEmptyPlanes;
    skips.lightOutsideBounds = options.skipLightOutsideBounds;
    skips.invisibleLight = options.skipInvisibleLight;
    skips.straightLight = options.skipStraightLight;
    const SweepPlan plan = planSweep(frame, packed, skips, splat, !receiversLookLightUp(frame, packed, size));
    const int firstPlane = plan.firstPlane, lastPlane = plan.lastPlane;
    result.firstPlane = firstPlane;
    result.lastPlane = lastPlane;
    r.uploadLightPlan(plan);
    if (splat) {  // every queue's dispatch starts with no workgroup (x = 0, y = z = 1)
        std::vector<std::uint32_t> args(lightQueueDispatchBytes(size) / sizeof(std::uint32_t), 1u);
        for (std::size_t i = 0; i < args.size(); i += 3) args[i] = 0;
        vk::upload(r.stream, *r.lightQueueDispatch, args.data(), args.size() * sizeof(std::uint32_t));
    }
    const bool timed = bool(r.queries);
    const bool passTimed = timed && options.passTimings;
    if (passTimed) r.ensurePassQueries();
    double lightNs = 0.0, viewNs = 0.0;
    const std::uint64_t timestampMask =
        ctx.timestampValidBits() >= 64 ? ~0ull : ((1ull << ctx.timestampValidBits()) - 1);
    double gpuNs = 0.0;
    int planesPerSubmission = std::clamp(options.firstSubmissionPlanes, 1, kMaxPlanesPerSubmission);
    int next = firstPlane;  // the next plane to record
    bool initialised = false;

    while (true) {
        const int first = next;
        // The initialisation counts as one of the first submission's planes (it was plane 0).
        const int budget = initialised ? planesPerSubmission : planesPerSubmission - 1;
        const int last = std::max(first, std::min(lastPlane + 1, first + budget));  // exclusive
        vk::Recorder rec(r.stream.begin());
        if (timed) {
            vkCmdResetQueryPool(rec.commands(), r.queries.get(), 0, 2);
            vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT, r.queries.get(), 0);
        }
        // Per-pass timestamps: marks[i] is the pass (0 light, 1 view) that ran between
        // timestamps i and i + 1.
        std::vector<int> marks;
        if (passTimed) {
            vkCmdResetQueryPool(rec.commands(), r.passQueries.get(), 0, kPassQueries);
            vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, r.passQueries.get(), 0);
        }
        auto mark = [&](int pass) {
            if (!passTimed) return;
            marks.push_back(pass);
            vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, r.passQueries.get(),
                                 std::uint32_t(marks.size()));
        };
        rec.bindDescriptorSet(pipelineLayout, r.layout.set());
        // A light pass over `texels` of plane `plane`, whose swept texels are `swept` (and whose
        // unrefracted light comes from `sources` of the plane before).
        auto dispatchLight = [&](VkPipeline pipeline, std::uint32_t plane, std::uint32_t light, const TexelRect& texels,
                                 const TexelRect& swept, const TexelRect& sources, const TexelRect& resolved) {
            if (texels.empty()) return;
            rec.bindPipeline(pipeline);
            const gpu::SweepPush push{plane,           light,          0, 0, texels.corners(), swept.corners(),
                                      sources.corners(), resolved.corners()};
            rec.push(pipelineLayout, &push, sizeof push);
            rec.dispatchCovering(texels.x1 - texels.x0, texels.y1 - texels.y0, gpu::WORKGROUP_X, gpu::WORKGROUP_Y);
        };
        // A pass over all of a w x h grid (the view passes, and light_init over the light grid).
        auto dispatch = [&](VkPipeline pipeline, std::uint32_t plane, std::uint32_t light, std::uint32_t w,
                            std::uint32_t h) {
            const TexelRect all{0, 0, w, h};
            dispatchLight(pipeline, plane, light, all, all, all, all);
        };

        int plane = first;
        if (!initialised) {
            const std::array<VkImage, 6> images{r.lightIntensity->get(), r.lightDirection->get(),
                                                r.viewPosition->get(),   r.viewDirection->get(),
                                                r.viewRadiance->get(),   r.viewThroughput->get()};
            rec.imagesToGeneral(images);
            // The splat targets start empty; light_resolve empties them again after each plane.
            if (splat) rec.zeroForCompute(r.lightFlux->get());
            if (records) rec.zeroForCompute(r.recordIndex->get());  // no record counted yet
            if (splat) rec.zeroForCompute(r.lightQueue->get());      // no ray queued yet
            // The light starts on the plane before the first one stepped: in front of it nothing
            // has met the light yet. The view rays start on plane 0.
            for (std::uint32_t l = 0; l < size.lights; ++l)
                dispatch(lightInit, std::uint32_t(firstPlane - 1), l, size.lightWidth, size.lightHeight);
            if (plan.straightLight) {  // the straight light, in one step per ray, up to where it is stepped
                rec.computeToCompute();
                for (std::uint32_t l = 0; l < size.lights; ++l) {
                    rec.bindPipeline(lightStraight);
                    gpu::SweepPush push{};
                    push.light = l;
                    push.resolved = gpu::uvec4(std::uint32_t(firstPlane), std::uint32_t(lastPlane), 0, 0);
                    rec.push(pipelineLayout, &push, sizeof push);
                    rec.dispatchCovering(size.lightWidth, size.lightHeight, gpu::WORKGROUP_X, gpu::WORKGROUP_Y);
                }
            }
            mark(0);
            if (perPlaneView) {
                dispatch(viewInit, 0, 0, size.width, size.height);
            } else {
                // Every view ray through every plane, leaving its records; then the records are
                // bucketed by plane and each plane's answer dispatch is sized.
                rec.bindPipeline(viewTrace);
                gpu::SweepPush push{};
                push.resolved = gpu::uvec4(std::uint32_t(firstPlane), std::uint32_t(lastPlane), 0, 0);
                rec.push(pipelineLayout, &push, sizeof push);
                rec.dispatchCovering(size.width, size.height, gpu::WORKGROUP_X, gpu::WORKGROUP_Y);
                if (records) {
                    rec.computeToCompute();
                    dispatch(recordsSort, 0, 0, 1, 1);
                    rec.computeToCompute();
                    dispatch(recordsScatter, 0, 0, size.width, size.height);
                }
            }
            if (records) rec.computeToIndirectAndCompute();
            else rec.computeToCompute();
            mark(1);
            initialised = true;
        }
        for (; plane < last; ++plane) {
            const std::size_t j = std::size_t(plane);
            if (splat) {
                for (std::uint32_t l = 0; l < size.lights; ++l) {
                    const LightPlan& lp = plan.lights[l];
                    dispatchLight(lightClassify, std::uint32_t(plane), l, lp.stepped[j], lp.swept[j], lp.sources[j],
                                  lp.resolved[j]);
                }
                rec.computeToIndirectAndCompute();  // the queues of plane j -> their steps
                for (std::uint32_t l = 0; l < size.lights; ++l) {
                    const LightPlan& lp = plan.lights[l];
                    for (std::uint32_t q = 0; q < gpu::LIGHT_QUEUES; ++q) {
                        rec.bindPipeline(lightSplat[q]);
                        const gpu::SweepPush push{std::uint32_t(plane), l, 0, 0, lp.stepped[j].corners(),
                                                  lp.swept[j].corners(), lp.sources[j].corners(), lp.resolved[j].corners()};
                        rec.push(pipelineLayout, &push, sizeof push);
                        const std::uint64_t slot = (std::uint64_t(l) * size.planes + j) * gpu::LIGHT_QUEUES + q;
                        rec.dispatchIndirect(r.lightQueueDispatch->get(), slot * 3 * sizeof(std::uint32_t));
                    }
                }
                rec.computeToCompute();  // flux splatted onto plane j -> its resolve
                for (std::uint32_t l = 0; l < size.lights; ++l) {
                    const TexelRect& resolved = plan.lights[l].resolved[j];
                    dispatchLight(lightResolve, std::uint32_t(plane), l, resolved, resolved, resolved, resolved);
                }
            } else {
                for (std::uint32_t l = 0; l < size.lights; ++l) {
                    const TexelRect& swept = plan.lights[l].swept[j];
                    dispatchLight(lightStep, std::uint32_t(plane), l, swept, swept, swept, swept);
                }
            }
            for (std::uint32_t l = 0; l < size.lights; ++l)
                result.lightTexelsSwept += (plan.straightLight ? plan.lights[l].stepped[j] : plan.lights[l].swept[j]).area();
            result.lightTexelsInGrid += std::uint64_t(size.lights) * size.lightWidth * size.lightHeight;
            mark(0);
            if (perPlaneView || records) rec.computeToCompute();  // light of plane j -> view pass of plane j
            if (perPlaneView) {
                dispatch(viewStep, std::uint32_t(plane), 0, size.width, size.height);
            } else if (records) {  // the records of plane j, answered from the light of plane j-1
                rec.bindPipeline(viewAnswer);
                gpu::SweepPush push{};
                push.plane = std::uint32_t(plane);
                rec.push(pipelineLayout, &push, sizeof push);
                rec.dispatchIndirect(r.recordDispatch->get(), VkDeviceSize(plane) * 3 * sizeof(std::uint32_t));
            }
            rec.computeToCompute();  // view and light of plane j -> plane j + 1
            if (perPlaneView || records) mark(1);
        }
        const bool finished = last > lastPlane;
        if (finished) {
            dispatch(viewFinish, std::uint32_t(planes - 1), 0, size.width, size.height);
            mark(1);
        }
        if (timed) vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT, r.queries.get(), 1);
        if (finished) {
            // The next render discards it again (imagesToGeneral from UNDEFINED).
            rec.computeToCopySource(r.viewRadiance->get());
            VkBufferImageCopy region{};
            region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
            region.imageExtent = {size.width, size.height, 1};
            vkCmdCopyImageToBuffer(rec.commands(), r.viewRadiance->get(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                                   r.readback->get(), 1, &region);
            if (splat || records) rec.computeToTransfer();
            if (splat) {
                const VkBufferCopy ledger{0, 0, gpu::LIGHT_FLUX_HEADER * sizeof(float)};
                vkCmdCopyBuffer(rec.commands(), r.lightFlux->get(), r.ledgerReadback->get(), 1, &ledger);
            }
            if (records) {
                const VkBufferCopy header{0, 0, gpu::RECORD_INDEX_HEADER * sizeof(std::uint32_t)};
                vkCmdCopyBuffer(rec.commands(), r.recordIndex->get(), r.recordReadback->get(), 1, &header);
            }
            rec.transferToHost();
        }

        const auto submitted = Clock::now();
        r.stream.submit();
        const double wallChunkMs = std::chrono::duration<double, std::milli>(Clock::now() - submitted).count();
        result.dispatches += rec.dispatches();
        result.barriers += rec.barriers();
        result.submissions++;

        double chunkMs = wallChunkMs;
        if (timed) {
            std::array<std::uint64_t, 2> ticks{};
            VK_CHECK(vkGetQueryPoolResults(ctx.device(), r.queries.get(), 0, 2, sizeof ticks, ticks.data(),
                                           sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
            const std::uint64_t delta = ((ticks[1] & timestampMask) - (ticks[0] & timestampMask)) & timestampMask;
            const double ns = double(delta) * ctx.timestampPeriodNs();
            gpuNs += ns;
            chunkMs = ns * 1e-6;
        }
        if (passTimed && !marks.empty()) {
            std::vector<std::uint64_t> ticks(marks.size() + 1);
            VK_CHECK(vkGetQueryPoolResults(ctx.device(), r.passQueries.get(), 0, std::uint32_t(ticks.size()),
                                           ticks.size() * sizeof(std::uint64_t), ticks.data(), sizeof(std::uint64_t),
                                           VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
            for (std::size_t i = 0; i < marks.size(); ++i) {
                const std::uint64_t delta = ((ticks[i + 1] & timestampMask) - (ticks[i] & timestampMask)) & timestampMask;
                (marks[i] == 0 ? lightNs : viewNs) += double(delta) * ctx.timestampPeriodNs();
            }
        }
        next = last;
        if (options.progress) options.progress(finished ? planes : next, planes);
        if (finished) break;

        // Planes per submission from the measured cost per plane, so that one submission stays
        // near the target (well below the watchdogs' seconds).
        const int done = std::max(1, last - first);
        const double perPlaneMs = std::max(1e-3, chunkMs / double(done));
        planesPerSubmission = std::clamp(int(options.submissionTargetMs / perPlaneMs), 1, kMaxPlanesPerSubmission);
    }

    result.gpuMs = timed ? gpuNs * 1e-6 : -1.0;
    if (passTimed) {
        result.lightMs = lightNs * 1e-6;
        result.viewMs = viewNs * 1e-6;
    }
    result.image = ImageRGBA(int(size.width), int(size.height));
    r.readback->read(result.image.pixels.data(), result.image.pixels.size() * sizeof(float));
    if (records) {
        std::array<std::uint32_t, gpu::RECORD_INDEX_HEADER> header{};
        r.recordReadback->read(header.data(), sizeof header);
        result.viewRecordsDropped = header[gpu::RECORD_INDEX_DROPPED];
        result.viewRecords = header[gpu::RECORD_INDEX_TOTAL] - result.viewRecordsDropped;
    }
    if (splat) {
        std::array<float, gpu::LIGHT_FLUX_HEADER> ledger{};
        r.ledgerReadback->read(ledger.data(), sizeof ledger);
        const double texelArea = double(frame.lightGrid.z) * double(frame.lightGrid.w);
        const glm::dvec3 extent = glm::dvec3(frame.boundsMax) - glm::dvec3(frame.boundsMin);
        for (std::uint32_t l = 0; l < size.lights; ++l) {
            const glm::dvec3 d = glm::abs(glm::dvec3(frame.lights[l].direction)), e(frame.lights[l].irradiance);
            const double area = d.x * extent.y * extent.z + d.y * extent.x * extent.z + d.z * extent.x * extent.y;
            result.lightLedger.push_back({ledger[l * gpu::LIGHT_LEDGER_FLOATS + gpu::LIGHT_LEDGER_REFLECTED] * texelArea,
                                          ledger[l * gpu::LIGHT_LEDGER_FLOATS + gpu::LIGHT_LEDGER_TURNED_BACK] * texelArea,
                                          (e.x + e.y + e.z) / 3.0 * area});
        }
    }
    result.wallMs = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    return result;
}

}  // namespace caustica
