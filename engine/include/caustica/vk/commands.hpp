// Command recording: one reusable command buffer with its fence, barriers that say what they
// order, and host <-> device transfers.
#pragma once

#include <chrono>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <caustica/vk/context.hpp>
#include <caustica/vk/memory.hpp>

namespace caustica::vk {

// A command pool with one primary command buffer and a fence: begin(), record, submit(); the
// buffer is reset and reused by the next begin(). submit() waits with a timeout and throws
// VulkanError on VK_TIMEOUT or VK_ERROR_DEVICE_LOST instead of hanging.
class CommandStream {
public:
    CommandStream(Context& context, const std::string& name);
    CommandStream(CommandStream&&) noexcept = default;

    VkCommandBuffer begin();
    void submit(std::chrono::milliseconds timeout = Context::kDefaultTimeout);
    VkCommandBuffer commands() const noexcept { return commands_; }
    Context& context() const noexcept { return *context_; }

private:
    Context* context_;
    UniqueCommandPool pool_;
    VkCommandBuffer commands_ = VK_NULL_HANDLE;  // freed with the pool
    UniqueFence fence_;
};

// Records into a command buffer and counts what it records.
class Recorder {
public:
    explicit Recorder(VkCommandBuffer commands) : commands_(commands) {}
    VkCommandBuffer commands() const noexcept { return commands_; }

    void bindPipeline(VkPipeline pipeline);
    void bindDescriptorSet(VkPipelineLayout layout, VkDescriptorSet set);
    void push(VkPipelineLayout layout, const void* data, std::uint32_t bytes);
    // Dispatches enough workgroups of size local (x, y) to cover width x height invocations.
    void dispatchCovering(std::uint32_t width, std::uint32_t height, std::uint32_t localX, std::uint32_t localY);

    // One dispatch whose workgroup counts a compute shader wrote into `buffer` at `offset`.
    void dispatchIndirect(VkBuffer buffer, VkDeviceSize offset);

    // Compute-shader storage writes before -> compute-shader storage reads and writes after.
    void computeToCompute();
    // The same, and indirect dispatches that read what they wrote as their workgroup counts.
    void computeToIndirectAndCompute();
    // Compute-shader storage writes before -> copies after (readback).
    void computeToTransfer();
    // Copies before -> host reads after the fence (readback).
    void transferToHost();
    // Copies before -> compute-shader storage reads and writes after (staged uploads).
    void transferToCompute();
    // Discards the contents of `images` and makes them GENERAL for compute-shader storage access
    // and copies (all in one barrier).
    void imagesToGeneral(std::span<const VkImage> images);
    // Compute-shader storage writes to `image` (GENERAL) -> copies from it in
    // TRANSFER_SRC_OPTIMAL, the layout copies want.
    void computeToCopySource(VkImage image);
    // Copies from `image` (TRANSFER_SRC_OPTIMAL) -> compute-shader storage access in GENERAL.
    void copySourceToCompute(VkImage image);
    // Fills `buffer` with zeros, ordered before later compute-shader access.
    void zeroForCompute(VkBuffer buffer);
    // The same for a buffer that compute shaders used before: their reads and writes are ordered
    // before the fill too (a buffer cleared between passes).
    void rezeroForCompute(VkBuffer buffer);

    std::uint64_t dispatches() const noexcept { return dispatches_; }
    std::uint64_t barriers() const noexcept { return barriers_; }

private:
    void imageBarrier(VkImage image, VkImageLayout oldLayout, VkImageLayout newLayout, VkPipelineStageFlags2 srcStage,
                      VkAccessFlags2 srcAccess, VkPipelineStageFlags2 dstStage, VkAccessFlags2 dstAccess);
    void memoryBarrier(VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess, VkPipelineStageFlags2 dstStage,
                       VkAccessFlags2 dstAccess);
    VkCommandBuffer commands_;
    std::uint64_t dispatches_ = 0;
    std::uint64_t barriers_ = 0;
};

// Host data -> buffer: a memcpy where the buffer is host-visible, otherwise (or when
// `forceStaging`) a staging buffer and a copy, submitted and waited for on `stream`. The copy is
// ordered before later compute-shader access.
void upload(CommandStream& stream, Buffer& destination, const void* data, VkDeviceSize bytes, bool forceStaging = false);

// Buffer -> host, through a readback buffer where `source` is not host-visible.
void download(CommandStream& stream, Buffer& source, void* data, VkDeviceSize bytes);

// One layer of an rgba32f image (in GENERAL layout, last written by a compute shader) -> host,
// width * height * 4 floats, row 0 first.
std::vector<float> downloadImage(CommandStream& stream, const Image& image, std::uint32_t layer = 0);

}  // namespace caustica::vk
