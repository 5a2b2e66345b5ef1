// The two light transports (light_transport.hpp): their buffers, pipelines and passes.
#include "sweep/light_transport.hpp"

#include <algorithm>
#include <vector>

#include <caustica/shaders/light_classify.h>
#include <caustica/shaders/light_init.h>
#include <caustica/shaders/light_resolve.h>
#include <caustica/shaders/light_splat.h>
#include <caustica/shaders/light_step.h>
#include <caustica/shaders/light_straight.h>

#include "sweep/resources.hpp"

namespace caustica {

namespace {

constexpr VkBufferUsageFlags kCopied = VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT;

// The light starts on the plane before the first one stepped: in front of it nothing has met the
// light yet.
void recordLightInit(PassRecorder& pass, VkPipeline init, const SweepSetup& s) {
    for (std::uint32_t l = 0; l < s.size.lights; ++l)
        pass.grid(init, std::uint32_t(s.plan.firstPlane) - 1, l, s.size.lightWidth, s.size.lightHeight);
}

// Light rays that keep their own state from plane to plane: per plane they are sorted into queues
// by the work their step needs (light_classify), each queue stepped by a light_splat pipeline
// specialized to it, and the flux splatted onto the plane resolved into the light images
// (light_resolve). With a plan of straight light, the light goes to its receivers in one pass.
class ForwardTransport final : public LightTransport {
public:
    using LightTransport::LightTransport;
    LightTransportKind kind() const override { return LightTransportKind::Forward; }

    void prepare(SweepLayout& layout, vk::CommandStream& stream, const SweepSetup& s) override {
        ensureStorageBuffer(context_, layout, flux_, gpu::BINDING_LIGHT_FLUX, lightFluxBytes(s.size), kCopied);
        ensureStorageBuffer(context_, layout, raysEven_, gpu::BINDING_LIGHT_RAYS, lightRayBytes(s.size));
        ensureStorageBuffer(context_, layout, raysOdd_, gpu::BINDING_LIGHT_RAYS_ODD, lightRayBytes(s.size));
        ensureStorageBuffer(context_, layout, queue_, gpu::BINDING_LIGHT_QUEUE, lightQueueBytes(s.size), kCopied);
        ensureStorageBuffer(context_, layout, queueDispatch_, gpu::BINDING_LIGHT_QUEUE_DISPATCH,
                            lightQueueDispatchBytes(s.size),
                            VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT);
        if (!ledgerReadback_)
            ledgerReadback_.emplace(context_, gpu::LIGHT_FLUX_HEADER * sizeof(float), VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                    vk::MemoryUse::Readback, "light ledger readback");
        // Every queue's dispatch starts with no workgroup (x = 0, y = z = 1).
        std::vector<std::uint32_t> args(lightQueueDispatchBytes(s.size) / sizeof(std::uint32_t), 1u);
        for (std::size_t i = 0; i < args.size(); i += 3) args[i] = 0;
        vk::upload(stream, *queueDispatch_, args.data(), args.size() * sizeof(std::uint32_t));
        uploadPlan(layout, stream, s.plan);
    }

    void choosePipelines(vk::PipelineCache& pipelines, const vk::SpecConstants& constants, const SweepSetup& s) override {
        init_ = pipelines.get(CAUSTICA_SHADER(light_init), constants);
        classify_ = pipelines.get(CAUSTICA_SHADER(light_classify), constants);
        resolve_ = pipelines.get(CAUSTICA_SHADER(light_resolve), constants);
        straight_ = s.plan.straightLight ? pipelines.get(CAUSTICA_SHADER(light_straight), constants) : VK_NULL_HANDLE;
        for (std::uint32_t q = 0; q < gpu::LIGHT_QUEUES; ++q) {  // each with only its queue's code
            vk::SpecConstants queue = constants;
            if (q != gpu::LIGHT_QUEUE_MEDIA) queue.set(gpu::SPEC_LIGHT_QUEUE, q);
            splat_[q] = pipelines.get(CAUSTICA_SHADER(light_splat), queue);
        }
    }

    void recordStart(PassRecorder& pass, const SweepSetup& s) override {
        vk::Recorder& rec = pass.rec();
        rec.zeroForCompute(flux_->get());   // light_resolve empties it again after each plane
        rec.zeroForCompute(queue_->get());  // no ray queued yet
        recordLightInit(pass, init_, s);
        if (!s.plan.straightLight) return;
        // In one step per ray, up to where the light passes take it over.
        rec.computeToCompute();
        const gpu::uvec4 planes(std::uint32_t(s.plan.firstPlane), std::uint32_t(s.plan.lastPlane), 0, 0);
        for (std::uint32_t l = 0; l < s.size.lights; ++l)
            pass.grid(straight_, 0, l, s.size.lightWidth, s.size.lightHeight, planes);
    }

    void recordPlane(PassRecorder& pass, const SweepSetup& s, std::size_t j) override {
        vk::Recorder& rec = pass.rec();
        const auto plane = std::uint32_t(j);
        pass.begin(SweepSection::LightClassify);
        for (std::uint32_t l = 0; l < s.size.lights; ++l) {
            const LightPlan& lp = s.plan.lights[l];
            pass.texels(classify_, plane, l, lp.stepped[j], lp.swept[j], lp.sources[j], lp.resolved[j]);
        }
        rec.computeToIndirectAndCompute();  // the queues of plane j -> their steps
        pass.begin(SweepSection::LightSteps);
        for (std::uint32_t l = 0; l < s.size.lights; ++l) {
            const LightPlan& lp = s.plan.lights[l];
            const gpu::SweepPush push{plane, l, 0, 0, lp.stepped[j].corners(), lp.swept[j].corners(),
                                      lp.sources[j].corners(), lp.resolved[j].corners()};
            for (std::uint32_t q = 0; q < gpu::LIGHT_QUEUES; ++q) {
                const std::uint64_t slot = (std::uint64_t(l) * s.size.planes + j) * gpu::LIGHT_QUEUES + q;
                pass.indirect(splat_[q], push, queueDispatch_->get(), slot * 3 * sizeof(std::uint32_t));
            }
        }
        rec.computeToCompute();  // flux splatted onto plane j -> its resolve
        pass.begin(SweepSection::LightResolve);
        for (std::uint32_t l = 0; l < s.size.lights; ++l) {
            const TexelRect& resolved = s.plan.lights[l].resolved[j];
            pass.texels(resolve_, plane, l, resolved, resolved, resolved, resolved);
        }
    }

    bool copiesToHost() const override { return true; }
    void recordCopiesToHost(vk::Recorder& rec) override {
        const VkBufferCopy ledger{0, 0, gpu::LIGHT_FLUX_HEADER * sizeof(float)};
        vkCmdCopyBuffer(rec.commands(), flux_->get(), ledgerReadback_->get(), 1, &ledger);
    }

    // The ledger: per light the flux reflected at interfaces and turned back against the sweep
    // (in texel units), beside the flux into the bounds.
    void readResults(const SweepSetup& s, RenderResult& result) override {
        std::array<float, gpu::LIGHT_FLUX_HEADER> ledger{};
        ledgerReadback_->read(ledger.data(), sizeof ledger);
        const double texelArea = double(s.frame.lightTexel.x) * double(s.frame.lightTexel.y);
        const glm::dvec3 extent = glm::dvec3(s.frame.boundsMax) - glm::dvec3(s.frame.boundsMin);
        for (std::uint32_t l = 0; l < s.size.lights; ++l) {
            const glm::dvec3 d = glm::abs(glm::dvec3(s.frame.lights[l].direction)), e(s.frame.lights[l].irradiance);
            const double area = d.x * extent.y * extent.z + d.y * extent.x * extent.z + d.z * extent.x * extent.y;
            result.lightLedger.push_back({ledger[l * gpu::LIGHT_LEDGER_FLOATS + gpu::LIGHT_LEDGER_REFLECTED] * texelArea,
                                          ledger[l * gpu::LIGHT_LEDGER_FLOATS + gpu::LIGHT_LEDGER_TURNED_BACK] * texelArea,
                                          (e.x + e.y + e.z) / 3.0 * area});
        }
    }

private:
    // The stepped texels of every light and plane, for light_straight (a token where there are none).
    void uploadPlan(SweepLayout& layout, vk::CommandStream& stream, const SweepPlan& plan) {
        std::vector<gpu::uvec4> stepped;
        if (plan.straightLight)
            for (const LightPlan& lp : plan.lights)
                for (const TexelRect& t : lp.stepped) stepped.push_back(t.corners());
        if (stepped.empty()) stepped.emplace_back(0u);
        const VkDeviceSize bytes = stepped.size() * sizeof(gpu::uvec4);
        if (!plan_ || plan_->size() < bytes) plan_.reset();
        ensureStorageBuffer(context_, layout, plan_, gpu::BINDING_LIGHT_PLAN, plan_ ? plan_->size() : bytes,
                     VK_BUFFER_USAGE_TRANSFER_DST_BIT);
        vk::upload(stream, *plan_, stepped.data(), bytes);
    }

    std::optional<vk::Buffer> flux_, raysEven_, raysOdd_, queue_, queueDispatch_, plan_;
    std::optional<vk::Buffer> ledgerReadback_;  // the light flux buffer's ledger, read after the sweep
    VkPipeline init_ = VK_NULL_HANDLE, classify_ = VK_NULL_HANDLE, resolve_ = VK_NULL_HANDLE, straight_ = VK_NULL_HANDLE;
    std::array<VkPipeline, gpu::LIGHT_QUEUES> splat_{};  // one per queue
};

// The paper's transport: per plane each swept texel is traced back to the plane before, its light
// looked up and filtered there, and the caustic taken from the ratio of areas (light_step).
class GatherTransport final : public LightTransport {
public:
    using LightTransport::LightTransport;
    LightTransportKind kind() const override { return LightTransportKind::Gather; }

    void prepare(SweepLayout& layout, vk::CommandStream&, const SweepSetup&) override {
        if (!token_)
            token_.emplace(context_, kMinBuffer, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::MemoryUse::DeviceLocal,
                           "light transport token");
        for (std::uint32_t b : {gpu::BINDING_LIGHT_FLUX, gpu::BINDING_LIGHT_RAYS, gpu::BINDING_LIGHT_RAYS_ODD,
                                gpu::BINDING_LIGHT_QUEUE, gpu::BINDING_LIGHT_QUEUE_DISPATCH, gpu::BINDING_LIGHT_PLAN})
            layout.bind(b, *token_);
    }

    void choosePipelines(vk::PipelineCache& pipelines, const vk::SpecConstants& constants, const SweepSetup&) override {
        init_ = pipelines.get(CAUSTICA_SHADER(light_init), constants);
        step_ = pipelines.get(CAUSTICA_SHADER(light_step), constants);
    }

    void recordStart(PassRecorder& pass, const SweepSetup& s) override { recordLightInit(pass, init_, s); }

    void recordPlane(PassRecorder& pass, const SweepSetup& s, std::size_t j) override {
        pass.begin(SweepSection::LightSteps);
        for (std::uint32_t l = 0; l < s.size.lights; ++l) {
            const TexelRect& swept = s.plan.lights[l].swept[j];
            pass.texels(step_, std::uint32_t(j), l, swept, swept, swept, swept);
        }
    }

private:
    std::optional<vk::Buffer> token_;  // bound where the forward transport has its buffers
    VkPipeline init_ = VK_NULL_HANDLE, step_ = VK_NULL_HANDLE;
};

}  // namespace

std::unique_ptr<LightTransport> makeLightTransport(vk::Context& context, LightTransportKind kind) {
    if (kind == LightTransportKind::Gather) return std::make_unique<GatherTransport>(context);
    return std::make_unique<ForwardTransport>(context);
}

}  // namespace caustica
