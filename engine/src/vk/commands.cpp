// Command streams, counted recording, barriers and transfers.
#include <caustica/vk/commands.hpp>
#include "vk/struct.hpp"

#include <vector>

namespace caustica::vk {

CommandStream::CommandStream(Context& context, const std::string& name) : context_(&context) {
    auto poolInfo = make<VkCommandPoolCreateInfo>(VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO);
    poolInfo.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    poolInfo.queueFamilyIndex = context.queueFamily();
    VkCommandPool pool = VK_NULL_HANDLE;
    VK_CHECK(vkCreateCommandPool(context.device(), &poolInfo, nullptr, &pool));
    pool_ = UniqueCommandPool(context.device(), pool);
    context.name(pool, VK_OBJECT_TYPE_COMMAND_POOL, name + " pool");

    auto alloc = make<VkCommandBufferAllocateInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO);
    alloc.commandPool = pool;
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    VK_CHECK(vkAllocateCommandBuffers(context.device(), &alloc, &commands_));
    context.name(commands_, VK_OBJECT_TYPE_COMMAND_BUFFER, name);

    auto fenceInfo = make<VkFenceCreateInfo>(VK_STRUCTURE_TYPE_FENCE_CREATE_INFO);
    VkFence fence = VK_NULL_HANDLE;
    VK_CHECK(vkCreateFence(context.device(), &fenceInfo, nullptr, &fence));
    fence_ = UniqueFence(context.device(), fence);
    context.name(fence, VK_OBJECT_TYPE_FENCE, name + " fence");
}

VkCommandBuffer CommandStream::begin() {
    VK_CHECK(vkResetCommandBuffer(commands_, 0));
    auto info = make<VkCommandBufferBeginInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO);
    info.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    VK_CHECK(vkBeginCommandBuffer(commands_, &info));
    return commands_;
}

void CommandStream::submit(std::chrono::milliseconds timeout) {
    VK_CHECK(vkEndCommandBuffer(commands_));
    context_->submitAndWait(commands_, fence_.get(), timeout);
}

// ---------------------------------------------------------------------------------------------

void Recorder::bindPipeline(VkPipeline pipeline) { vkCmdBindPipeline(commands_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline); }

void Recorder::bindDescriptorSet(VkPipelineLayout layout, VkDescriptorSet set) {
    vkCmdBindDescriptorSets(commands_, VK_PIPELINE_BIND_POINT_COMPUTE, layout, 0, 1, &set, 0, nullptr);
}

void Recorder::push(VkPipelineLayout layout, const void* data, std::uint32_t bytes) {
    vkCmdPushConstants(commands_, layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, bytes, data);
}

void Recorder::dispatchCovering(std::uint32_t width, std::uint32_t height, std::uint32_t localX, std::uint32_t localY) {
    vkCmdDispatch(commands_, (width + localX - 1) / localX, (height + localY - 1) / localY, 1);
    dispatches_++;
}

void Recorder::dispatchIndirect(VkBuffer buffer, VkDeviceSize offset) {
    vkCmdDispatchIndirect(commands_, buffer, offset);
    dispatches_++;
}

void Recorder::computeToIndirectAndCompute() {
    memoryBarrier(VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                  VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                  VK_ACCESS_2_INDIRECT_COMMAND_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_READ_BIT |
                      VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
}

void Recorder::memoryBarrier(VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess, VkPipelineStageFlags2 dstStage,
                             VkAccessFlags2 dstAccess) {
    auto barrier = make<VkMemoryBarrier2>(VK_STRUCTURE_TYPE_MEMORY_BARRIER_2);
    barrier.srcStageMask = srcStage;
    barrier.srcAccessMask = srcAccess;
    barrier.dstStageMask = dstStage;
    barrier.dstAccessMask = dstAccess;
    auto dep = make<VkDependencyInfo>(VK_STRUCTURE_TYPE_DEPENDENCY_INFO);
    dep.memoryBarrierCount = 1;
    dep.pMemoryBarriers = &barrier;
    vkCmdPipelineBarrier2(commands_, &dep);
    barriers_++;
}

void Recorder::computeToCompute() {
    memoryBarrier(VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                  VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                  VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
}

void Recorder::computeToTransfer() {
    memoryBarrier(VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                  VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT);
}

void Recorder::transferToHost() {
    memoryBarrier(VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
                  VK_ACCESS_2_HOST_READ_BIT);
}

void Recorder::zeroForCompute(VkBuffer buffer) {
    vkCmdFillBuffer(commands_, buffer, 0, VK_WHOLE_SIZE, 0);
    memoryBarrier(VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                  VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
}

void Recorder::rezeroForCompute(VkBuffer buffer) {
    memoryBarrier(VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                  VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                  VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    zeroForCompute(buffer);
}

void Recorder::transferToCompute() {
    memoryBarrier(VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                  VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
}

void Recorder::imagesToGeneral(std::span<const VkImage> images) {
    if (images.empty()) return;
    std::vector<VkImageMemoryBarrier2> barriers;
    for (VkImage image : images) {
        auto b = make<VkImageMemoryBarrier2>(VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2);
        // Earlier work on these images (a previous render's copies and shader accesses) must
        // finish before the layout transition discards their contents.
        b.srcStageMask = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT;
        b.srcAccessMask = VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT;
        b.dstStageMask = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT;
        b.dstAccessMask = VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT |
                          VK_ACCESS_2_TRANSFER_READ_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT;
        b.oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        b.newLayout = VK_IMAGE_LAYOUT_GENERAL;
        b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        b.image = image;
        b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, VK_REMAINING_MIP_LEVELS, 0, VK_REMAINING_ARRAY_LAYERS};
        barriers.push_back(b);
    }
    auto dep = make<VkDependencyInfo>(VK_STRUCTURE_TYPE_DEPENDENCY_INFO);
    dep.imageMemoryBarrierCount = std::uint32_t(barriers.size());
    dep.pImageMemoryBarriers = barriers.data();
    vkCmdPipelineBarrier2(commands_, &dep);
    barriers_++;
}

void Recorder::imageBarrier(VkImage image, VkImageLayout oldLayout, VkImageLayout newLayout,
                            VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess, VkPipelineStageFlags2 dstStage,
                            VkAccessFlags2 dstAccess) {
    auto b = make<VkImageMemoryBarrier2>(VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2);
    b.srcStageMask = srcStage;
    b.srcAccessMask = srcAccess;
    b.dstStageMask = dstStage;
    b.dstAccessMask = dstAccess;
    b.oldLayout = oldLayout;
    b.newLayout = newLayout;
    b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.image = image;
    b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, VK_REMAINING_MIP_LEVELS, 0, VK_REMAINING_ARRAY_LAYERS};
    auto dep = make<VkDependencyInfo>(VK_STRUCTURE_TYPE_DEPENDENCY_INFO);
    dep.imageMemoryBarrierCount = 1;
    dep.pImageMemoryBarriers = &b;
    vkCmdPipelineBarrier2(commands_, &dep);
    barriers_++;
}

void Recorder::computeToCopySource(VkImage image) {
    imageBarrier(image, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                 VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                 VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT);
}

void Recorder::copySourceToCompute(VkImage image) {
    imageBarrier(image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_2_COPY_BIT,
                 VK_ACCESS_2_NONE, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                 VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
}

// ---------------------------------------------------------------------------------------------

void upload(CommandStream& stream, Buffer& destination, const void* data, VkDeviceSize bytes, bool forceStaging) {
    if (bytes == 0) return;
    if (destination.hostVisible() && !forceStaging) {
        // Host writes before vkQueueSubmit are visible to the device without a barrier.
        destination.write(data, bytes);
        return;
    }
    Buffer staging(stream.context(), bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryUse::Upload,
                   destination.name() + " staging");
    staging.write(data, bytes);
    Recorder rec(stream.begin());
    VkBufferCopy region{0, 0, bytes};
    vkCmdCopyBuffer(rec.commands(), staging.get(), destination.get(), 1, &region);
    rec.transferToCompute();
    stream.submit();
}

void download(CommandStream& stream, Buffer& source, void* data, VkDeviceSize bytes) {
    if (bytes == 0) return;
    if (source.hostVisible()) {
        source.read(data, bytes);
        return;
    }
    Buffer readback(stream.context(), bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::Readback,
                    source.name() + " readback");
    Recorder rec(stream.begin());
    // Shader writes to `source` must be complete and visible to the copy.
    rec.computeToTransfer();
    VkBufferCopy region{0, 0, bytes};
    vkCmdCopyBuffer(rec.commands(), source.get(), readback.get(), 1, &region);
    rec.transferToHost();
    stream.submit();
    readback.read(data, bytes);
}

std::vector<float> downloadImage(CommandStream& stream, const Image& image, std::uint32_t layer) {
    const VkDeviceSize bytes = VkDeviceSize(image.width()) * image.height() * Image::kTexelBytes;
    Buffer readback(stream.context(), bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::Readback,
                    image.name() + " readback");
    Recorder rec(stream.begin());
    rec.computeToCopySource(image.get());
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, layer, 1};
    region.imageExtent = {image.width(), image.height(), 1};
    vkCmdCopyImageToBuffer(rec.commands(), image.get(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback.get(), 1, &region);
    rec.copySourceToCompute(image.get());  // left as it was found: GENERAL, for shaders
    rec.transferToHost();
    stream.submit();
    std::vector<float> out(std::size_t(bytes / sizeof(float)));
    readback.read(out.data(), bytes);
    return out;
}

}  // namespace caustica::vk
