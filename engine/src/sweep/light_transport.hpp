// How the sweep carries light from plane to plane. Two transports share one interface: the
// forward one (light rays that keep their own state, splat their flux onto each plane and deposit
// it on receivers: docs/method.md, "Forward light transport") and the paper's gather (each texel
// traced back to the plane before, the area ratio for the caustics). Each owns the buffers only it
// uses and binds tokens for the other's bindings, chooses its pipelines, and records its passes at
// the start of the sweep and on each plane; the renderer does not know which one runs.
#pragma once

#include <array>
#include <memory>
#include <optional>

#include <caustica/bindings.hpp>
#include <caustica/renderer.hpp>
#include <caustica/sweep/plan.hpp>
#include <caustica/vk/commands.hpp>
#include <caustica/vk/memory.hpp>
#include <caustica/vk/pipeline.hpp>

#include "sweep/pass_recorder.hpp"

namespace caustica {

// What the light transports see of one render's sweep.
struct SweepSetup {
    gpu::FrameParams frame{};
    SweepSize size;
    SweepPlan plan;
};

class LightTransport {
public:
    explicit LightTransport(vk::Context& context) : context_(context) {}
    virtual ~LightTransport() = default;
    LightTransport(const LightTransport&) = delete;
    LightTransport& operator=(const LightTransport&) = delete;

    virtual LightTransportKind kind() const = 0;
    // (Re)creates this transport's buffers for `s` where their sizes changed, uploads what they
    // start with, and binds them (tokens for the bindings it does not use).
    virtual void prepare(SweepLayout& layout, vk::CommandStream& stream, const SweepSetup& s) = 0;
    // Its pipelines, specialized by `constants`.
    virtual void choosePipelines(vk::PipelineCache& pipelines, const vk::SpecConstants& constants,
                                 const SweepSetup& s) = 0;
    // Before the first plane: the light made ready on the plane in front of it.
    virtual void recordStart(PassRecorder& pass, const SweepSetup& s) = 0;
    // The light passes of plane `j`, every light, each in its section (SweepSection::LightClassify,
    // LightSteps, LightResolve: the ones it has).
    virtual void recordPlane(PassRecorder& pass, const SweepSetup& s, std::size_t j) = 0;
    // After the last plane: what the host reads back (after a transfer barrier the renderer records).
    virtual bool copiesToHost() const { return false; }
    virtual void recordCopiesToHost(vk::Recorder&) {}
    // What it read back, into `result` (the ledger of light it could not follow).
    virtual void readResults(const SweepSetup&, RenderResult&) {}

protected:
    vk::Context& context_;
};

std::unique_ptr<LightTransport> makeLightTransport(vk::Context& context, LightTransportKind kind);

}  // namespace caustica
