// The commands of one submission of the sweep: its dispatches over texel rectangles, whole grids
// and indirect arguments, in named, timed sections.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include <caustica/sweep/plan.hpp>
#include <caustica/vk/commands.hpp>
#include <caustica_shared.h>

#include "vk/struct.hpp"

namespace caustica {

// The named sections of a sweep's commands: each is timed (per-pass timestamps, summed per section
// into RenderResult::sections), labelled for debuggers (RenderDoc, Nsight: VK_EXT_debug_utils)
// and its dispatches counted.
// The light's part of each plane comes in three: the forward transport's classification of its
// rays into queues, the steps (the forward splats, the gather's lookups back) and the forward
// resolve of the splatted flux.
enum class SweepSection : std::uint8_t {
    LightStart,
    ViewTrace,
    LightClassify,
    LightSteps,
    LightResolve,
    ViewAnswers,
    ViewFinish
};
inline constexpr std::size_t kSweepSections = 7;
inline constexpr const char* kSweepSectionNames[kSweepSections] = {
    "light start", "view trace", "light classify", "light steps", "light resolve", "view answers", "view finish"};
inline constexpr bool isLightSection(SweepSection s) {
    return s == SweepSection::LightStart || s == SweepSection::LightClassify || s == SweepSection::LightSteps ||
           s == SweepSection::LightResolve;
}

// One submission's commands: the dispatches of the sweep's passes, in named sections
// (sections()[i] ran between timestamps i and i + 1 of the pass query pool).
class PassRecorder {
public:
    PassRecorder(vk::Recorder& rec, VkPipelineLayout layout, VkQueryPool passQueries, bool labels)
        : rec_(rec), layout_(layout), passQueries_(passQueries), labels_(labels) {}
    ~PassRecorder() = default;

    vk::Recorder& rec() { return rec_; }
    const std::vector<SweepSection>& sections() const { return sections_; }
    // Dispatches recorded per section.
    const std::array<std::uint64_t, kSweepSections>& dispatches() const { return dispatches_; }

    // Closes the open section, if any, and opens `section`.
    void begin(SweepSection section) {
        end();
        open_ = section;
        openDispatches_ = rec_.dispatches();
        if (labels_) {
            auto label = vk::make<VkDebugUtilsLabelEXT>(VK_STRUCTURE_TYPE_DEBUG_UTILS_LABEL_EXT);
            label.pLabelName = kSweepSectionNames[std::size_t(section)];
            vkCmdBeginDebugUtilsLabelEXT(rec_.commands(), &label);
        }
    }
    // Closes the open section: its timestamp, its dispatch count, the end of its label.
    void end() {
        if (!open_) return;
        dispatches_[std::size_t(*open_)] += rec_.dispatches() - openDispatches_;
        if (passQueries_) {
            sections_.push_back(*open_);
            vkCmdWriteTimestamp2(rec_.commands(), VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, passQueries_,
                                 std::uint32_t(sections_.size()));
        }
        if (labels_) vkCmdEndDebugUtilsLabelEXT(rec_.commands());
        open_.reset();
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
    bool labels_;
    std::optional<SweepSection> open_;
    std::uint64_t openDispatches_ = 0;
    std::vector<SweepSection> sections_;
    std::array<std::uint64_t, kSweepSections> dispatches_{};
};

}  // namespace caustica
