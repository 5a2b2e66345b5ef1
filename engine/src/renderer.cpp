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

#include <caustica/bindings.hpp>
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
    for (std::uint32_t b = 0; b < 6; ++b)
        if (s.bufferBytes[b] > limits.maxStorageBufferRange)
            throw ResourceError(sweepBinding(b).setting,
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

namespace {

// What one render records: its sizes, plan, pipelines and which passes it has.
struct Sweep {
    gpu::FrameParams frame;
    SweepSize size;
    SweepPlan plan;
    bool splat = true;         // the forward transport (light rays), or the gather
    bool records = false;      // the view rays leave light records
    bool perPlaneView = false; // the per-plane view pass (the oracle) instead of the trace
    VkPipeline lightInit = VK_NULL_HANDLE, lightStep = VK_NULL_HANDLE, lightClassify = VK_NULL_HANDLE,
               lightResolve = VK_NULL_HANDLE, lightStraight = VK_NULL_HANDLE;
    std::array<VkPipeline, gpu::LIGHT_QUEUES> lightSplat{};  // one per queue
    VkPipeline viewInit = VK_NULL_HANDLE, viewStep = VK_NULL_HANDLE, viewTrace = VK_NULL_HANDLE,
               recordsSort = VK_NULL_HANDLE, recordsScatter = VK_NULL_HANDLE, viewAnswer = VK_NULL_HANDLE,
               viewFinish = VK_NULL_HANDLE;
};

// One submission's commands: the dispatches of the sweep's passes, and the per-pass timestamps
// (marks[i] is the pass, 0 light or 1 view, that ran between timestamps i and i + 1).
class PassRecorder {
public:
    PassRecorder(vk::Recorder& rec, VkPipelineLayout layout, VkQueryPool passQueries)
        : rec_(rec), layout_(layout), passQueries_(passQueries) {}

    vk::Recorder& rec() { return rec_; }
    const std::vector<int>& marks() const { return marks_; }

    void mark(int pass) {
        if (!passQueries_) return;
        marks_.push_back(pass);
        vkCmdWriteTimestamp2(rec_.commands(), VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, passQueries_, std::uint32_t(marks_.size()));
    }
    // A pass over `texels` of plane `plane` (the light passes' rectangles in the push constants).
    void texels(VkPipeline pipeline, std::uint32_t plane, std::uint32_t light, const TexelRect& texels,
                const TexelRect& swept, const TexelRect& sources, const TexelRect& resolved) {
        if (texels.empty()) return;
        push(pipeline, {plane, light, 0, 0, texels.corners(), swept.corners(), sources.corners(), resolved.corners()});
        rec_.dispatchCovering(texels.x1 - texels.x0, texels.y1 - texels.y0, gpu::WORKGROUP_X, gpu::WORKGROUP_Y);
    }
    // A pass over all of a w x h grid (the view passes, light_init over the light grid), with
    // `planes` (first, last) in push.resolved.
    void grid(VkPipeline pipeline, std::uint32_t plane, std::uint32_t light, std::uint32_t w, std::uint32_t h,
              gpu::uvec4 planes = gpu::uvec4(0u)) {
        const TexelRect all{0, 0, w, h};
        gpu::SweepPush p{plane, light, 0, 0, all.corners(), all.corners(), all.corners(), all.corners()};
        if (planes != gpu::uvec4(0u)) p.resolved = planes;
        push(pipeline, p);
        rec_.dispatchCovering(w, h, gpu::WORKGROUP_X, gpu::WORKGROUP_Y);
    }
    // An indirect pass whose workgroup counts lie at `offset` of `args`.
    void indirect(VkPipeline pipeline, const gpu::SweepPush& p, VkBuffer args, VkDeviceSize offset) {
        push(pipeline, p);
        rec_.dispatchIndirect(args, offset);
    }

private:
    void push(VkPipeline pipeline, const gpu::SweepPush& p) {
        rec_.bindPipeline(pipeline);
        rec_.push(layout_, &p, sizeof p);
    }
    vk::Recorder& rec_;
    VkPipelineLayout layout_;
    VkQueryPool passQueries_;
    std::vector<int> marks_;
};

}  // namespace

// Whether the scene fits its uniform buffers (SPEC_SCENE_IN_UBO).
static bool fitsSceneUniforms(const PackedScene& packed) {
    return packed.shapes.size() <= gpu::SCENE_UBO_SHAPES && packed.perturbations.size() <= gpu::SCENE_UBO_PERTURBATIONS &&
           packed.nodes.size() <= gpu::SCENE_UBO_NODES && packed.objects.size() <= gpu::SCENE_UBO_OBJECTS &&
           packed.materials.size() <= gpu::SCENE_UBO_MATERIALS;
}

struct Renderer::Impl {
    vk::Context& context;
    SweepLayout layout;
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
                      VkBufferUsageFlags extraUsage) {
        if (buffer && buffer->size() == bytes) return;
        buffer.reset();
        buffer.emplace(context, bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | extraUsage, vk::MemoryUse::DeviceLocal,
                       sweepBinding(binding).name);
        layout.bind(binding, *buffer);
    }

    // Creates the storage image of `binding` (a 2D array where the table says so) and binds it.
    void makeImage(std::optional<vk::Image>& image, std::uint32_t binding, std::uint32_t width, std::uint32_t height,
                   std::uint32_t layers) {
        const vk::BindingSpec& row = sweepBinding(binding);
        image.emplace(context, width, height, layers, row.kind == vk::BindingKind::StorageImageArray, row.name);
        layout.bind(binding, *image);
    }

    void ensureResources(const SweepSize& s) {
        const std::uint32_t layers = 2 * std::max<std::uint32_t>(1, s.lights);
        if (!lightIntensity || lightIntensity->width() != s.lightWidth || lightIntensity->height() != s.lightHeight ||
            lightIntensity->layers() != layers) {
            lightIntensity.reset();
            lightDirection.reset();
            makeImage(lightIntensity, gpu::BINDING_LIGHT_INTENSITY, s.lightWidth, s.lightHeight, layers);
            makeImage(lightDirection, gpu::BINDING_LIGHT_DIRECTION, s.lightWidth, s.lightHeight, layers);
        }
        constexpr VkBufferUsageFlags copied = VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
        constexpr VkBufferUsageFlags indirect = VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT;
        ensureBuffer(lightFlux, gpu::BINDING_LIGHT_FLUX, lightFluxBytes(s), copied);
        if (!ledgerReadback)
            ledgerReadback.emplace(context, gpu::LIGHT_FLUX_HEADER * sizeof(float), VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                   vk::MemoryUse::Readback, "light ledger readback");
        if (!lightRaysEven || lightRaysEven->size() != lightRayBytes(s)) {
            lightRaysEven.reset();
            lightRaysOdd.reset();
            lightRaysEven.emplace(context, lightRayBytes(s), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::MemoryUse::DeviceLocal,
                                  sweepBinding(gpu::BINDING_LIGHT_RAYS).name);
            lightRaysOdd.emplace(context, lightRayBytes(s), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::MemoryUse::DeviceLocal,
                                 sweepBinding(gpu::BINDING_LIGHT_RAYS_ODD).name);
            layout.bind(gpu::BINDING_LIGHT_RAYS, *lightRaysEven);
            layout.bind(gpu::BINDING_LIGHT_RAYS_ODD, *lightRaysOdd);
        }
        ensureBuffer(viewRecords, gpu::BINDING_VIEW_RECORDS, viewRecordBytes(s), 0);
        ensureBuffer(recordIndex, gpu::BINDING_RECORD_INDEX, recordIndexBytes(s), copied);
        ensureBuffer(recordDispatch, gpu::BINDING_RECORD_DISPATCH, recordDispatchBytes(s), indirect);
        ensureBuffer(lightQueue, gpu::BINDING_LIGHT_QUEUE, lightQueueBytes(s), copied);
        ensureBuffer(lightQueueDispatch, gpu::BINDING_LIGHT_QUEUE_DISPATCH, lightQueueDispatchBytes(s),
                     indirect | VK_BUFFER_USAGE_TRANSFER_DST_BIT);
        if (!recordReadback)
            recordReadback.emplace(context, gpu::RECORD_INDEX_HEADER * sizeof(std::uint32_t), VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                   vk::MemoryUse::Readback, "view record header readback");
        if (!viewPosition || viewPosition->width() != s.width || viewPosition->height() != s.height) {
            viewPosition.reset();
            viewDirection.reset();
            viewRadiance.reset();
            viewThroughput.reset();
            readback.reset();
            makeImage(viewPosition, gpu::BINDING_VIEW_POSITION, s.width, s.height, 1);
            makeImage(viewDirection, gpu::BINDING_VIEW_DIRECTION, s.width, s.height, 1);
            makeImage(viewRadiance, gpu::BINDING_VIEW_RADIANCE, s.width, s.height, 1);
            makeImage(viewThroughput, gpu::BINDING_VIEW_THROUGHPUT, s.width, s.height, 1);
            readback.emplace(context, VkDeviceSize(s.width) * s.height * kTexel, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                             vk::MemoryUse::Readback, "radiance readback");
        }
        for (std::uint32_t b = 0; b < 6; ++b) {
            if (buffers[b] && buffers[b]->size() >= s.bufferBytes[b]) continue;
            buffers[b].reset();
            // Grow with headroom so that editing a scene rarely reallocates.
            // The headroom stays within maxStorageBufferRange, since the whole buffer is bound.
            const VkDeviceSize limit = context.limits().maxStorageBufferRange;
            const VkDeviceSize size =
                b == 0 ? s.bufferBytes[b] : std::max<VkDeviceSize>(s.bufferBytes[b], std::min(limit, 2 * s.bufferBytes[b]));
            const VkBufferUsageFlags usage = b == gpu::BINDING_FRAME ? VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT : VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
            buffers[b].emplace(context, size, usage | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                               vk::MemoryUse::DeviceLocal, sweepBinding(b).name);
            layout.bind(b, *buffers[b]);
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
                              vk::MemoryUse::DeviceLocal, sweepBinding(gpu::BINDING_LIGHT_PLAN).name);
            layout.bind(gpu::BINDING_LIGHT_PLAN, *lightPlan);
        }
        vk::upload(stream, *lightPlan, stepped.data(), bytes);
    }

    // The sweep's commands, stage by stage (defined after Renderer::Impl).
    void recordStart(PassRecorder& pass, const Sweep& s);
    void recordPlane(PassRecorder& pass, const Sweep& s, std::size_t j);
    void recordFinish(PassRecorder& pass, const Sweep& s);
    void recordCopiesToHost(vk::Recorder& rec, const Sweep& s);
    void readResults(const Sweep& s, RenderResult& result);

    // Adds the GPU time between the per-pass timestamps to the light's or the view's total.
    void addPassTimes(const std::vector<int>& marks, double& lightNs, double& viewNs) const {
        if (marks.empty()) return;
        std::vector<std::uint64_t> ticks(marks.size() + 1);
        VK_CHECK(vkGetQueryPoolResults(context.device(), passQueries.get(), 0, std::uint32_t(ticks.size()),
                                       ticks.size() * sizeof(std::uint64_t), ticks.data(), sizeof(std::uint64_t),
                                       VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
        const std::uint64_t mask =
            context.timestampValidBits() >= 64 ? ~0ull : ((1ull << context.timestampValidBits()) - 1);
        for (std::size_t i = 0; i < marks.size(); ++i) {
            const std::uint64_t delta = ((ticks[i + 1] & mask) - (ticks[i] & mask)) & mask;
            (marks[i] == 0 ? lightNs : viewNs) += double(delta) * context.timestampPeriodNs();
        }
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

    template <class T>
    void uploadUniforms(std::size_t index, const std::vector<T>& data) {
        if (!sceneUniforms[index]) {
            const std::uint32_t binding = gpu::BINDING_SHAPES_UBO + std::uint32_t(index);
            sceneUniforms[index].emplace(context, kSceneUniformBytes[index],
                                         VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                         vk::MemoryUse::DeviceLocal, sweepBinding(binding).name);
            layout.bind(binding, *sceneUniforms[index]);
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

// The specialization of a scene: its features, and its arrays read from the uniform copies
// where they fit them.
static vk::SpecConstants sceneConstants(const Scene& scene, const PackedScene& packed) {
    vk::SpecConstants constants = specializationConstants(deriveFeatures(scene));
    if (fitsSceneUniforms(packed)) constants.set(gpu::SPEC_SCENE_IN_UBO, true);
    return constants;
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
    const vk::SpecConstants constants = sceneConstants(scene, packed);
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


// The pipelines of a sweep, specialized by `constants`.
static void choosePipelines(vk::PipelineCache& pipelines, const vk::SpecConstants& constants, Sweep& s) {
    auto get = [&](bool wanted, const vk::ShaderCode& code) { return wanted ? pipelines.get(code, constants) : VK_NULL_HANDLE; };
    s.lightInit = get(true, CAUSTICA_SHADER(light_init));
    s.lightStep = get(!s.splat, CAUSTICA_SHADER(light_step));
    s.lightClassify = get(s.splat, CAUSTICA_SHADER(light_classify));
    s.lightResolve = get(s.splat, CAUSTICA_SHADER(light_resolve));
    s.lightStraight = get(s.splat && s.plan.straightLight, CAUSTICA_SHADER(light_straight));
    for (std::uint32_t q = 0; q < gpu::LIGHT_QUEUES && s.splat; ++q) {  // each with only its queue's code
        vk::SpecConstants queue = constants;
        if (q != gpu::LIGHT_QUEUE_MEDIA) queue.set(gpu::SPEC_LIGHT_QUEUE, q);
        s.lightSplat[q] = pipelines.get(CAUSTICA_SHADER(light_splat), queue);
    }
    s.viewInit = get(s.perPlaneView, CAUSTICA_SHADER(view_init));
    s.viewStep = get(s.perPlaneView, CAUSTICA_SHADER(view_step));
    s.viewTrace = get(!s.perPlaneView, CAUSTICA_SHADER(view_trace));
    s.recordsSort = get(s.records, CAUSTICA_SHADER(view_records_sort));
    s.recordsScatter = get(s.records, CAUSTICA_SHADER(view_records_scatter));
    s.viewAnswer = get(s.records, CAUSTICA_SHADER(view_answer));
    s.viewFinish = get(true, CAUSTICA_SHADER(view_finish));
}

// Before the first plane: the images and counters made ready, the light initialised (and the
// straight light carried to its receivers), every view ray traced and its records bucketed.
void Renderer::Impl::recordStart(PassRecorder& pass, const Sweep& s) {
    vk::Recorder& rec = pass.rec();
    const std::array<VkImage, 6> images{lightIntensity->get(), lightDirection->get(), viewPosition->get(),
                                        viewDirection->get(),  viewRadiance->get(),   viewThroughput->get()};
    rec.imagesToGeneral(images);
    if (s.splat) rec.zeroForCompute(lightFlux->get());      // light_resolve empties it again after each plane
    if (s.records) rec.zeroForCompute(recordIndex->get());  // no record counted yet
    if (s.splat) rec.zeroForCompute(lightQueue->get());     // no ray queued yet
    const auto first = std::uint32_t(s.plan.firstPlane), last = std::uint32_t(s.plan.lastPlane);
    // The light starts on the plane before the first one stepped: in front of it nothing has met
    // the light yet. The view rays start on plane 0.
    for (std::uint32_t l = 0; l < s.size.lights; ++l)
        pass.grid(s.lightInit, first - 1, l, s.size.lightWidth, s.size.lightHeight);
    if (s.plan.straightLight) {  // in one step per ray, up to where the light passes take it over
        rec.computeToCompute();
        for (std::uint32_t l = 0; l < s.size.lights; ++l)
            pass.grid(s.lightStraight, 0, l, s.size.lightWidth, s.size.lightHeight, gpu::uvec4(first, last, 0, 0));
    }
    pass.mark(0);
    if (s.perPlaneView) {
        pass.grid(s.viewInit, 0, 0, s.size.width, s.size.height);
    } else {
        // Every view ray through every plane, leaving its records; then the records are bucketed
        // by plane and each plane's answer dispatch is sized.
        pass.grid(s.viewTrace, 0, 0, s.size.width, s.size.height, gpu::uvec4(first, last, 0, 0));
        if (s.records) {
            rec.computeToCompute();
            pass.grid(s.recordsSort, 0, 0, 1, 1);
            rec.computeToCompute();
            pass.grid(s.recordsScatter, 0, 0, s.size.width, s.size.height);
        }
    }
    if (s.records) rec.computeToIndirectAndCompute();
    else rec.computeToCompute();
    pass.mark(1);
}

// Plane j: the light passes of every light, then the view's records of the plane (or the
// per-plane view pass).
void Renderer::Impl::recordPlane(PassRecorder& pass, const Sweep& s, std::size_t j) {
    vk::Recorder& rec = pass.rec();
    const auto plane = std::uint32_t(j);
    if (s.splat) {
        for (std::uint32_t l = 0; l < s.size.lights; ++l) {
            const LightPlan& lp = s.plan.lights[l];
            pass.texels(s.lightClassify, plane, l, lp.stepped[j], lp.swept[j], lp.sources[j], lp.resolved[j]);
        }
        rec.computeToIndirectAndCompute();  // the queues of plane j -> their steps
        for (std::uint32_t l = 0; l < s.size.lights; ++l) {
            const LightPlan& lp = s.plan.lights[l];
            const gpu::SweepPush push{plane, l, 0, 0, lp.stepped[j].corners(), lp.swept[j].corners(),
                                      lp.sources[j].corners(), lp.resolved[j].corners()};
            for (std::uint32_t q = 0; q < gpu::LIGHT_QUEUES; ++q) {
                const std::uint64_t slot = (std::uint64_t(l) * s.size.planes + j) * gpu::LIGHT_QUEUES + q;
                pass.indirect(s.lightSplat[q], push, lightQueueDispatch->get(), slot * 3 * sizeof(std::uint32_t));
            }
        }
        rec.computeToCompute();  // flux splatted onto plane j -> its resolve
        for (std::uint32_t l = 0; l < s.size.lights; ++l) {
            const TexelRect& resolved = s.plan.lights[l].resolved[j];
            pass.texels(s.lightResolve, plane, l, resolved, resolved, resolved, resolved);
        }
    } else {
        for (std::uint32_t l = 0; l < s.size.lights; ++l) {
            const TexelRect& swept = s.plan.lights[l].swept[j];
            pass.texels(s.lightStep, plane, l, swept, swept, swept, swept);
        }
    }
    pass.mark(0);
    if (s.perPlaneView || s.records) rec.computeToCompute();  // light of plane j -> view pass of plane j
    if (s.perPlaneView) {
        pass.grid(s.viewStep, plane, 0, s.size.width, s.size.height);
    } else if (s.records) {  // the records of plane j, answered from the light of plane j-1
        gpu::SweepPush push{};
        push.plane = plane;
        pass.indirect(s.viewAnswer, push, recordDispatch->get(), VkDeviceSize(plane) * 3 * sizeof(std::uint32_t));
    }
    rec.computeToCompute();  // view and light of plane j -> plane j + 1
    if (s.perPlaneView || s.records) pass.mark(1);
}

// After the last plane: view_finish, then the radiance, the ledger and the records' header
// copied for the host.
void Renderer::Impl::recordFinish(PassRecorder& pass, const Sweep& s) {
    pass.grid(s.viewFinish, s.size.planes - 1, 0, s.size.width, s.size.height);
    pass.mark(1);
}

void Renderer::Impl::recordCopiesToHost(vk::Recorder& rec, const Sweep& s) {
    // The next render discards it again (imagesToGeneral from UNDEFINED).
    rec.computeToCopySource(viewRadiance->get());
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {s.size.width, s.size.height, 1};
    vkCmdCopyImageToBuffer(rec.commands(), viewRadiance->get(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback->get(), 1,
                           &region);
    if (s.splat || s.records) rec.computeToTransfer();
    if (s.splat) {
        const VkBufferCopy ledger{0, 0, gpu::LIGHT_FLUX_HEADER * sizeof(float)};
        vkCmdCopyBuffer(rec.commands(), lightFlux->get(), ledgerReadback->get(), 1, &ledger);
    }
    if (s.records) {
        const VkBufferCopy header{0, 0, gpu::RECORD_INDEX_HEADER * sizeof(std::uint32_t)};
        vkCmdCopyBuffer(rec.commands(), recordIndex->get(), recordReadback->get(), 1, &header);
    }
    rec.transferToHost();
}

// The image, the records' counts and the ledger, read after the last submission.
void Renderer::Impl::readResults(const Sweep& s, RenderResult& result) {
    result.image = ImageRGBA(int(s.size.width), int(s.size.height));
    readback->read(result.image.pixels.data(), result.image.pixels.size() * sizeof(float));
    if (s.records) {
        std::array<std::uint32_t, gpu::RECORD_INDEX_HEADER> header{};
        recordReadback->read(header.data(), sizeof header);
        result.viewRecordsDropped = header[gpu::RECORD_INDEX_DROPPED];
        result.viewRecords = header[gpu::RECORD_INDEX_TOTAL] - result.viewRecordsDropped;
    }
    if (!s.splat) return;
    std::array<float, gpu::LIGHT_FLUX_HEADER> ledger{};
    ledgerReadback->read(ledger.data(), sizeof ledger);
    const double texelArea = double(s.frame.lightGrid.z) * double(s.frame.lightGrid.w);
    const glm::dvec3 extent = glm::dvec3(s.frame.boundsMax) - glm::dvec3(s.frame.boundsMin);
    for (std::uint32_t l = 0; l < s.size.lights; ++l) {
        const glm::dvec3 d = glm::abs(glm::dvec3(s.frame.lights[l].direction)), e(s.frame.lights[l].irradiance);
        const double area = d.x * extent.y * extent.z + d.y * extent.x * extent.z + d.z * extent.x * extent.y;
        result.lightLedger.push_back({ledger[l * gpu::LIGHT_LEDGER_FLOATS + gpu::LIGHT_LEDGER_REFLECTED] * texelArea,
                                      ledger[l * gpu::LIGHT_LEDGER_FLOATS + gpu::LIGHT_LEDGER_TURNED_BACK] * texelArea,
                                      (e.x + e.y + e.z) / 3.0 * area});
    }
}

// The sweep's size, plan and flags for `scene` on this device (nothing allocated yet).
static Sweep planRender(const vk::Context& ctx, const Scene& scene, const PackedScene& packed, const RenderOptions& options,
                        std::string& depositsLeftOut) {
    Sweep s;
    s.frame = makeFrameParams(scene);
    // Without float atomic adds the splat transport cannot run: the paper's gather takes over.
    if (s.frame.shading.w == float(gpu::LIGHT_SPLAT) && !ctx.atomicFloatAddSupported())
        s.frame.shading.w = float(gpu::LIGHT_GATHER);
    s.splat = s.frame.shading.w == float(gpu::LIGHT_SPLAT);
    s.size = sweepSize(s.frame, packed);
    // Receivers (the first gpu::MAX_RECEIVER_SLOTS opaque objects) are lit by the flux the light
    // rays deposit on them where the deposits fit; otherwise they look the light up.
    depositsLeftOut = fitReceiverDeposits(ctx, s.size);
    s.frame.counts.z = s.size.receiverSlots;
    // The view rays leave records where they need the light (not with the per-plane oracle,
    // which looks it up on its plane).
    s.perPlaneView = options.perPlaneView;
    s.size.viewRecords = s.perPlaneView ? 0u : viewRecordPool(s.frame, packed, s.size, ctx.limits().maxStorageBufferRange);
    s.frame.counts.w = s.size.viewRecords;
    s.records = s.size.viewRecords > 0;
    SweepSkips skips;
    skips.emptyPlanes = options.skipEmptyPlanes;
    skips.lightOutsideBounds = options.skipLightOutsideBounds;
    skips.invisibleLight = options.skipInvisibleLight;
    skips.straightLight = options.skipStraightLight;
    s.plan = planSweep(s.frame, packed, skips, s.splat, !receiversLookLightUp(s.frame, packed, s.size));
    return s;
}

RenderResult Renderer::render(const Scene& scene, const RenderOptions& options) {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    Impl& r = *impl_;
    vk::Context& ctx = *context_;

    const PackedScene packed = packScene(scene);
    RenderResult result;
    Sweep s = planRender(ctx, scene, packed, options, result.depositsLeftOut);
    checkResources(ctx, s.size);  // before anything is allocated
    result.receiverSlots = s.size.receiverSlots;
    result.memory = estimateMemory(s.size);
    result.planes = int(s.size.planes);
    result.firstPlane = s.plan.firstPlane;
    result.lastPlane = s.plan.lastPlane;

    r.ensureResources(s.size);
    r.uploadScene(s.frame, packed);
    r.uploadLightPlan(s.plan);
    if (s.splat) {  // every queue's dispatch starts with no workgroup (x = 0, y = z = 1)
        std::vector<std::uint32_t> args(lightQueueDispatchBytes(s.size) / sizeof(std::uint32_t), 1u);
        for (std::size_t i = 0; i < args.size(); i += 3) args[i] = 0;
        vk::upload(r.stream, *r.lightQueueDispatch, args.data(), args.size() * sizeof(std::uint32_t));
    }

    // Specialization: the scene's features as constants (unset ones keep the general defaults).
    vk::SpecConstants constants;
    if (options.specialize) constants = sceneConstants(scene, packed);
    if (options.skipEmptyPixels) constants.set(gpu::SPEC_SKIP_EMPTY_PIXELS, true);
    result.specialization = constants.key();
    choosePipelines(r.pipelines, constants, s);

    const bool timed = bool(r.queries);
    const bool passTimed = timed && options.passTimings;
    if (passTimed) r.ensurePassQueries();
    double lightNs = 0.0, viewNs = 0.0, gpuNs = 0.0;
    const int planes = int(s.size.planes), lastPlane = s.plan.lastPlane;
    int planesPerSubmission = std::clamp(options.firstSubmissionPlanes, 1, kMaxPlanesPerSubmission);
    int next = s.plan.firstPlane;  // the next plane to record
    bool started = false;

    while (true) {
        // Planes [first, last) in this submission; the start counts as one of the first's planes.
        const int first = next;
        const int budget = started ? planesPerSubmission : planesPerSubmission - 1;
        const int last = std::max(first, std::min(lastPlane + 1, first + budget));
        const bool finished = last > lastPlane;
        vk::Recorder rec(r.stream.begin());
        if (timed) {
            vkCmdResetQueryPool(rec.commands(), r.queries.get(), 0, 2);
            vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT, r.queries.get(), 0);
        }
        if (passTimed) {
            vkCmdResetQueryPool(rec.commands(), r.passQueries.get(), 0, kPassQueries);
            vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, r.passQueries.get(), 0);
        }
        PassRecorder pass(rec, r.layout.pipelineLayout(), passTimed ? r.passQueries.get() : VK_NULL_HANDLE);
        rec.bindDescriptorSet(r.layout.pipelineLayout(), r.layout.set());
        if (!started) r.recordStart(pass, s);
        started = true;
        for (int plane = first; plane < last; ++plane) {
            r.recordPlane(pass, s, std::size_t(plane));
            for (const LightPlan& lp : s.plan.lights)
                result.lightTexelsSwept += (s.plan.straightLight ? lp.stepped : lp.swept)[std::size_t(plane)].area();
            result.lightTexelsInGrid += std::uint64_t(s.size.lights) * s.size.lightWidth * s.size.lightHeight;
        }
        if (finished) r.recordFinish(pass, s);
        if (timed) vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT, r.queries.get(), 1);
        if (finished) r.recordCopiesToHost(rec, s);

        const auto submitted = Clock::now();
        r.stream.submit();
        double chunkMs = std::chrono::duration<double, std::milli>(Clock::now() - submitted).count();
        result.dispatches += rec.dispatches();
        result.barriers += rec.barriers();
        result.submissions++;
        if (timed) {
            const double ns = r.elapsedNs();
            gpuNs += ns;
            chunkMs = ns * 1e-6;
        }
        if (passTimed) r.addPassTimes(pass.marks(), lightNs, viewNs);
        next = last;
        if (options.progress) options.progress(finished ? planes : next, planes);
        if (finished) break;
        // Planes per submission from the measured cost per plane, so that one submission stays
        // near the target (well below the watchdogs' seconds).
        const double perPlaneMs = std::max(1e-3, chunkMs / double(std::max(1, last - first)));
        planesPerSubmission = std::clamp(int(options.submissionTargetMs / perPlaneMs), 1, kMaxPlanesPerSubmission);
    }

    result.gpuMs = timed ? gpuNs * 1e-6 : -1.0;
    if (passTimed) {
        result.lightMs = lightNs * 1e-6;
        result.viewMs = viewNs * 1e-6;
    }
    r.readResults(s, result);
    result.wallMs = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    return result;
}

}  // namespace caustica
