// Thin move-only owners of Vulkan handles. Each knows the device (or instance) it belongs to and
// destroys its handle exactly once; members declared later are destroyed first, so an owner
// class lists its handles in creation order.
#pragma once

#include <utility>

#include <volk.h>

namespace caustica::vk {

// Owner of a handle destroyed by `(*Destroy)(parent, handle, nullptr)`. `Destroy` is the address
// of volk's function pointer, read at destruction time (after volk has loaded it).
template <class Parent, class Handle, auto* Destroy>
class Unique {
public:
    Unique() = default;
    Unique(Parent parent, Handle handle) noexcept : parent_(parent), handle_(handle) {}
    ~Unique() { reset(); }

    Unique(const Unique&) = delete;
    Unique& operator=(const Unique&) = delete;
    Unique(Unique&& other) noexcept
        : parent_(std::exchange(other.parent_, Parent{})), handle_(std::exchange(other.handle_, Handle{})) {}
    Unique& operator=(Unique&& other) noexcept {
        if (this != &other) {
            reset();
            parent_ = std::exchange(other.parent_, Parent{});
            handle_ = std::exchange(other.handle_, Handle{});
        }
        return *this;
    }

    Handle get() const noexcept { return handle_; }
    Parent parent() const noexcept { return parent_; }
    explicit operator bool() const noexcept { return handle_ != VK_NULL_HANDLE; }

    void reset() noexcept {
        if (handle_ != VK_NULL_HANDLE) (*Destroy)(parent_, handle_, nullptr);
        handle_ = VK_NULL_HANDLE;
    }
    Handle release() noexcept { return std::exchange(handle_, Handle{}); }

private:
    Parent parent_{};
    Handle handle_{};
};

using UniqueBuffer = Unique<VkDevice, VkBuffer, &vkDestroyBuffer>;
using UniqueImage = Unique<VkDevice, VkImage, &vkDestroyImage>;
using UniqueImageView = Unique<VkDevice, VkImageView, &vkDestroyImageView>;
using UniqueMemory = Unique<VkDevice, VkDeviceMemory, &vkFreeMemory>;
using UniqueShaderModule = Unique<VkDevice, VkShaderModule, &vkDestroyShaderModule>;
using UniquePipeline = Unique<VkDevice, VkPipeline, &vkDestroyPipeline>;
using UniquePipelineLayout = Unique<VkDevice, VkPipelineLayout, &vkDestroyPipelineLayout>;
using UniqueDescriptorSetLayout = Unique<VkDevice, VkDescriptorSetLayout, &vkDestroyDescriptorSetLayout>;
using UniqueDescriptorPool = Unique<VkDevice, VkDescriptorPool, &vkDestroyDescriptorPool>;
using UniqueCommandPool = Unique<VkDevice, VkCommandPool, &vkDestroyCommandPool>;
using UniqueFence = Unique<VkDevice, VkFence, &vkDestroyFence>;
using UniqueQueryPool = Unique<VkDevice, VkQueryPool, &vkDestroyQueryPool>;
using UniqueMessenger = Unique<VkInstance, VkDebugUtilsMessengerEXT, &vkDestroyDebugUtilsMessengerEXT>;

}  // namespace caustica::vk
