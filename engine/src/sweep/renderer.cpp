// The plane sweep (docs/method.md, docs/architecture.md): the view rays traced through every
// plane at the start, then per plane the light passes of the light transport and the answers to
// the view rays' records of that plane, then the finish. This file holds the renderer's resources,
// the stages of one render and its submissions.
#include <caustica/renderer.hpp>
#include "vk/struct.hpp"
#include "sweep/light_transport.hpp"
#include "sweep/pass_recorder.hpp"
#include "sweep/resources.hpp"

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
#include <caustica/shaders/view_answer.h>
#include <caustica/shaders/view_finish.h>
#include <caustica/shaders/view_init.h>
#include <caustica/shaders/view_records_scatter.h>
#include <caustica/shaders/view_records_sort.h>
#include <caustica/shaders/view_step.h>
#include <caustica/shaders/view_trace.h>

namespace caustica {

namespace {

// Most planes one submission may hold, and the timestamps per-pass timing needs for them: one at
// the start, one after the initialisation's light and view parts, four per plane (light classify,
// steps and resolve, view answers), one at the end.
constexpr int kMaxPlanesPerSubmission = 4096;
constexpr std::uint32_t kPassQueries = 4 * kMaxPlanesPerSubmission + 4;

// What one render records: its sizes and plan, its light transport, and which view passes it has.
struct Sweep : SweepSetup {
    LightTransport* light = nullptr;
    bool records = false;      // the view rays leave light records
    bool perPlaneView = false; // the per-plane view pass (the oracle) instead of the trace
    VkPipeline viewInit = VK_NULL_HANDLE, viewStep = VK_NULL_HANDLE, viewTrace = VK_NULL_HANDLE,
               recordsSort = VK_NULL_HANDLE, recordsScatter = VK_NULL_HANDLE, viewAnswer = VK_NULL_HANDLE,
               viewFinish = VK_NULL_HANDLE;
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
    std::array<std::optional<vk::Buffer>, std::size(kSceneInputs)> buffers;  // by their place in kSceneInputs
    std::optional<vk::Buffer> readback;
    MeshBvhCache meshCache;  // the last meshes' hierarchy
    std::optional<vk::Buffer> viewRecords, recordIndex, recordDispatch;
    std::optional<vk::Buffer> recordReadback;  // the record index's header, read after the sweep
    // The light transports, each with its own buffers, made on first use.
    std::array<std::unique_ptr<LightTransport>, 2> transports;
    // The scene's arrays as uniform buffers of fixed capacity (BINDING_SHAPES_UBO..), made once.
    std::array<std::optional<vk::Buffer>, 5> sceneUniforms;
    vk::UniqueQueryPool passQueries;  // created on the first render with passTimings

    LightTransport& transport(LightTransportKind kind) {
        auto& t = transports[kind == LightTransportKind::Forward ? 0 : 1];
        if (!t) t = makeLightTransport(context, kind);
        return *t;
    }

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
        ensureStorageBuffer(context, layout, viewRecords, gpu::BINDING_VIEW_RECORDS, viewRecordBytes(s), 0);
        ensureStorageBuffer(context, layout, recordIndex, gpu::BINDING_RECORD_INDEX, recordIndexBytes(s), copied);
        ensureStorageBuffer(context, layout, recordDispatch, gpu::BINDING_RECORD_DISPATCH, recordDispatchBytes(s), indirect);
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
        for (std::uint32_t i = 0; i < std::size(kSceneInputs); ++i) {
            const std::uint32_t b = kSceneInputs[i];
            if (buffers[i] && buffers[i]->size() >= s.bufferBytes[i]) continue;
            buffers[i].reset();
            // Grow with headroom so that editing a scene rarely reallocates.
            // The headroom stays within maxStorageBufferRange, since the whole buffer is bound.
            const VkDeviceSize limit = context.limits().maxStorageBufferRange;
            const VkDeviceSize size =
                b == 0 ? s.bufferBytes[i] : std::max<VkDeviceSize>(s.bufferBytes[i], std::min(limit, 2 * s.bufferBytes[i]));
            const VkBufferUsageFlags usage = b == gpu::BINDING_FRAME ? VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT : VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
            buffers[i].emplace(context, size, usage | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                               vk::MemoryUse::DeviceLocal, sweepBinding(b).name);
            layout.bind(b, *buffers[i]);
        }
    }

    // The sweep's commands, stage by stage (defined after Renderer::Impl).
    void recordStart(PassRecorder& pass, const Sweep& s);
    void recordPlane(PassRecorder& pass, const Sweep& s, std::size_t j);
    void recordFinish(PassRecorder& pass, const Sweep& s);
    void recordCopiesToHost(vk::Recorder& rec, const Sweep& s);
    void submitSweep(const Sweep& s, const RenderOptions& options, RenderResult& result);
    void readResults(const Sweep& s, RenderResult& result);

    // Adds the GPU time between the per-pass timestamps to the totals of their sections.
    void addPassTimes(const std::vector<SweepSection>& sections, std::array<double, kSweepSections>& ns) const {
        if (sections.empty()) return;
        std::vector<std::uint64_t> ticks(sections.size() + 1);
        VK_CHECK(vkGetQueryPoolResults(context.device(), passQueries.get(), 0, std::uint32_t(ticks.size()),
                                       ticks.size() * sizeof(std::uint64_t), ticks.data(), sizeof(std::uint64_t),
                                       VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
        const std::uint64_t mask =
            context.timestampValidBits() >= 64 ? ~0ull : ((1ull << context.timestampValidBits()) - 1);
        for (std::size_t i = 0; i < sections.size(); ++i) {
            const std::uint64_t delta = ((ticks[i + 1] & mask) - (ticks[i] & mask)) & mask;
            ns[std::size_t(sections[i])] += double(delta) * context.timestampPeriodNs();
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
        vk::upload(stream, *buffers[0], &frame, sizeof frame);  // kSceneInputs[0]: the frame
        uploadArray(gpu::BINDING_SHAPES, packed.shapes);
        uploadArray(gpu::BINDING_PERTURBATIONS, packed.perturbations);
        uploadArray(gpu::BINDING_NODES, packed.nodes);
        uploadArray(gpu::BINDING_OBJECTS, packed.objects);
        uploadArray(gpu::BINDING_MATERIALS, packed.materials);
        uploadArray(gpu::BINDING_MESH_NODES, packed.meshNodes);
        uploadArray(gpu::BINDING_MESH_TRIANGLES, packed.meshTriangles);
        uploadArray(gpu::BINDING_MESH_SHADING, packed.meshShading);
        uploadArray(gpu::BINDING_MESH_MATERIALS, packed.meshMaterials);
        uploadArray(gpu::BINDING_MESH_TEXELS, packed.meshTexels);
        uploadArray(gpu::BINDING_TRANSFER, packed.transfer);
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
        const auto i = std::size_t(std::find(std::begin(kSceneInputs), std::end(kSceneInputs), binding) - std::begin(kSceneInputs));
        if (data.empty()) {
            const std::array<std::uint8_t, kMinBuffer> zeros{};
            vk::upload(stream, *buffers[i], zeros.data(), zeros.size());
        } else {
            vk::upload(stream, *buffers[i], data.data(), data.size() * sizeof(T));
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
    const PackedScene packed = packScene(scene, &r.meshCache);
    const gpu::FrameParams frame = makeFrameParams(scene);
    SweepSize size = sweepSize(frame, packed);
    size.receiverSlots = 0;
    checkResources(*context_, size);
    r.ensureResources(size);
    r.uploadScene(frame, packed);
    const vk::SpecConstants constants = sceneConstants(scene, packed);
    const VkPipeline pipeline = r.pipelines.get(CAUSTICA_SHADER(bench_probe), constants);
    const SweepPlan plan = planSweep(frame, packed, SweepSkips{}, false, false);
    r.transport(size.transport).prepare(r.layout, r.stream, {frame, size, plan});  // every binding bound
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


// The pipelines of a sweep, specialized by `constants`: the light transport's, and the view's.
static void choosePipelines(vk::PipelineCache& pipelines, const vk::SpecConstants& constants, Sweep& s) {
    s.light->choosePipelines(pipelines, constants, s);
    auto get = [&](bool wanted, const vk::ShaderCode& code) { return wanted ? pipelines.get(code, constants) : VK_NULL_HANDLE; };
    s.viewInit = get(s.perPlaneView, CAUSTICA_SHADER(view_init));
    s.viewStep = get(s.perPlaneView, CAUSTICA_SHADER(view_step));
    s.viewTrace = get(!s.perPlaneView, CAUSTICA_SHADER(view_trace));
    s.recordsSort = get(s.records, CAUSTICA_SHADER(view_records_sort));
    s.recordsScatter = get(s.records, CAUSTICA_SHADER(view_records_scatter));
    s.viewAnswer = get(s.records, CAUSTICA_SHADER(view_answer));
    s.viewFinish = get(true, CAUSTICA_SHADER(view_finish));
}

// Before the first plane: the images and counters made ready, the light transport's start, every
// view ray traced (from plane 0) and its records bucketed.
void Renderer::Impl::recordStart(PassRecorder& pass, const Sweep& s) {
    vk::Recorder& rec = pass.rec();
    pass.begin(SweepSection::LightStart);
    const std::array<VkImage, 6> images{lightIntensity->get(), lightDirection->get(), viewPosition->get(),
                                        viewDirection->get(),  viewRadiance->get(),   viewThroughput->get()};
    rec.imagesToGeneral(images);
    if (s.records) rec.zeroForCompute(recordIndex->get());  // no record counted yet
    s.light->recordStart(pass, s);
    const auto first = std::uint32_t(s.plan.firstPlane), last = std::uint32_t(s.plan.lastPlane);
    pass.begin(SweepSection::ViewTrace);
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
}

// Plane j: the light passes of every light, then the view's records of the plane (or the
// per-plane view pass).
void Renderer::Impl::recordPlane(PassRecorder& pass, const Sweep& s, std::size_t j) {
    vk::Recorder& rec = pass.rec();
    const auto plane = std::uint32_t(j);
    s.light->recordPlane(pass, s, j);  // in the light's sections of the plane
    if (s.perPlaneView || s.records) {
        pass.begin(SweepSection::ViewAnswers);
        rec.computeToCompute();  // light of plane j -> view pass of plane j
    }
    if (s.perPlaneView) {
        pass.grid(s.viewStep, plane, 0, s.size.width, s.size.height);
    } else if (s.records) {  // the records of plane j, answered from the light of plane j-1
        gpu::SweepPush push{};
        push.plane = plane;
        pass.indirect(s.viewAnswer, push, recordDispatch->get(), VkDeviceSize(plane) * 3 * sizeof(std::uint32_t));
    }
    rec.computeToCompute();  // view and light of plane j -> plane j + 1
}

// After the last plane: view_finish, then the radiance, the ledger and the records' header
// copied for the host.
void Renderer::Impl::recordFinish(PassRecorder& pass, const Sweep& s) {
    pass.begin(SweepSection::ViewFinish);
    pass.grid(s.viewFinish, s.size.planes - 1, 0, s.size.width, s.size.height);
}

void Renderer::Impl::recordCopiesToHost(vk::Recorder& rec, const Sweep& s) {
    // The next render discards it again (imagesToGeneral from UNDEFINED).
    rec.computeToCopySource(viewRadiance->get());
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {s.size.width, s.size.height, 1};
    vkCmdCopyImageToBuffer(rec.commands(), viewRadiance->get(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback->get(), 1,
                           &region);
    if (s.light->copiesToHost() || s.records) rec.computeToTransfer();
    s.light->recordCopiesToHost(rec);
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
    s.light->readResults(s, result);
}

// The sweep's size, plan and flags for `scene` on this device (nothing allocated yet).
static Sweep planRender(const vk::Context& ctx, const Scene& scene, const PackedScene& packed, const RenderOptions& options,
                        std::string& depositsLeftOut) {
    Sweep s;
    s.frame = makeFrameParams(scene);
    // Without float atomic adds the forward transport cannot run: the paper's gather takes over.
    if (lightTransportOf(s.frame) == LightTransportKind::Forward && !ctx.atomicFloatAddSupported())
        setLightTransport(s.frame, LightTransportKind::Gather);
    s.size = sweepSize(s.frame, packed);
    // Receivers (the first gpu::MAX_RECEIVER_SLOTS opaque objects) are lit by the flux the light
    // rays deposit on them where the deposits fit; otherwise they look the light up.
    depositsLeftOut = fitReceiverDeposits(ctx, s.size);
    s.frame.receiverSlots = s.size.receiverSlots;
    // The view rays leave records where they need the light (not with the per-plane oracle,
    // which looks it up on its plane).
    s.perPlaneView = options.perPlaneView;
    s.frame.mediumStride = s.perPlaneView ? 0.0f : float(mediumRecordStride(s.frame, packed, s.size, ctx.limits().maxStorageBufferRange));
    s.size.viewRecords = s.perPlaneView ? 0u : viewRecordPool(s.frame, packed, s.size, ctx.limits().maxStorageBufferRange);
    s.frame.viewRecordPool = s.size.viewRecords;
    s.records = s.size.viewRecords > 0;
    SweepSkips skips;
    skips.emptyPlanes = options.skipEmptyPlanes;
    skips.lightOutsideBounds = options.skipLightOutsideBounds;
    skips.invisibleLight = options.skipInvisibleLight;
    skips.straightLight = options.skipStraightLight;
    s.plan = planSweep(s.frame, packed, skips, keepsLightRays(s.size), !receiversLookLightUp(s.frame, packed, s.size));
    return s;
}

// The sweep's submissions: the start, the planes, the finish and the copies to the host, as many
// planes to a submission as keep one near options.submissionTargetMs; their times and counts.
void Renderer::Impl::submitSweep(const Sweep& s, const RenderOptions& options, RenderResult& result) {
    using Clock = std::chrono::steady_clock;
    const bool timed = bool(queries);
    const bool passTimed = timed && options.passTimings;
    if (passTimed) ensurePassQueries();
    std::array<double, kSweepSections> sectionNs{};
    std::array<std::uint64_t, kSweepSections> sectionDispatches{};
    double gpuNs = 0.0;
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
        vk::Recorder rec(stream.begin());
        if (timed) {
            vkCmdResetQueryPool(rec.commands(), queries.get(), 0, 2);
            vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT, queries.get(), 0);
        }
        if (passTimed) {
            vkCmdResetQueryPool(rec.commands(), passQueries.get(), 0, kPassQueries);
            vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, passQueries.get(), 0);
        }
        PassRecorder pass(rec, layout.pipelineLayout(), passTimed ? passQueries.get() : VK_NULL_HANDLE,
                          context.debugLabelsEnabled());
        rec.bindDescriptorSet(layout.pipelineLayout(), layout.set());
        if (!started) recordStart(pass, s);
        started = true;
        for (int plane = first; plane < last; ++plane) {
            recordPlane(pass, s, std::size_t(plane));
            for (const LightPlan& lp : s.plan.lights)
                result.lightTexelsSwept += (s.plan.straightLight ? lp.stepped : lp.swept)[std::size_t(plane)].area();
            result.lightTexelsInGrid += std::uint64_t(s.size.lights) * s.size.lightWidth * s.size.lightHeight;
        }
        if (finished) recordFinish(pass, s);
        pass.end();
        if (timed) vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT, queries.get(), 1);
        if (finished) recordCopiesToHost(rec, s);

        const auto submitted = Clock::now();
        stream.submit();
        double chunkMs = std::chrono::duration<double, std::milli>(Clock::now() - submitted).count();
        result.dispatches += rec.dispatches();
        result.barriers += rec.barriers();
        result.submissions++;
        if (timed) {
            const double ns = elapsedNs();
            gpuNs += ns;
            chunkMs = ns * 1e-6;
        }
        if (passTimed) addPassTimes(pass.sections(), sectionNs);
        for (std::size_t i = 0; i < kSweepSections; ++i) sectionDispatches[i] += pass.dispatches()[i];
        next = last;
        if (options.progress) options.progress(finished ? planes : next, planes);
        if (finished) break;
        // Planes per submission from the measured cost per plane, so that one submission stays
        // near the target (well below the watchdogs' seconds).
        const double perPlaneMs = std::max(1e-3, chunkMs / double(std::max(1, last - first)));
        planesPerSubmission = std::clamp(int(options.submissionTargetMs / perPlaneMs), 1, kMaxPlanesPerSubmission);
    }

    result.gpuMs = timed ? gpuNs * 1e-6 : -1.0;
    if (passTimed) result.lightMs = result.viewMs = 0.0;
    for (std::size_t i = 0; i < kSweepSections; ++i) {
        const double ms = passTimed ? sectionNs[i] * 1e-6 : -1.0;
        result.sections.push_back({kSweepSectionNames[i], ms, sectionDispatches[i]});
        if (passTimed) (isLightSection(SweepSection(i)) ? result.lightMs : result.viewMs) += ms;
    }
}

RenderResult Renderer::render(const Scene& scene, const RenderOptions& options) {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    Impl& r = *impl_;
    vk::Context& ctx = *context_;

    const PackedScene packed = packScene(scene, &r.meshCache);
    RenderResult result;
    result.meshTriangles = packed.meshTriangles.size();
    result.bvhBuildMs = 1e3 * packed.bvhBuildSeconds;
    Sweep s = planRender(ctx, scene, packed, options, result.depositsLeftOut);
    result.mediumStride = std::uint32_t(s.frame.mediumStride);
    checkResources(ctx, s.size);  // before anything is allocated
    result.receiverSlots = s.size.receiverSlots;
    result.memory = estimateMemory(s.size);
    result.planes = int(s.size.planes);
    result.firstPlane = s.plan.firstPlane;
    result.lastPlane = s.plan.lastPlane;

    r.ensureResources(s.size);
    r.uploadScene(s.frame, packed);
    s.light = &r.transport(s.size.transport);
    s.light->prepare(r.layout, r.stream, s);

    // Specialization: the scene's features as constants (unset ones keep the general defaults).
    vk::SpecConstants constants;
    if (options.specialize) constants = sceneConstants(scene, packed);
    if (options.skipEmptyPixels) constants.set(gpu::SPEC_SKIP_EMPTY_PIXELS, true);
    result.specialization = constants.key();
    choosePipelines(r.pipelines, constants, s);

    r.submitSweep(s, options, result);
    r.readResults(s, result);
    result.wallMs = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    return result;
}

}  // namespace caustica
