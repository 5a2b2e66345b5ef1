// The Vulkan context: instance (API 1.3), optional validation with a recording messenger, one
// physical device, one logical device with one compute queue, and the memory allocator.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <caustica/vk/error.hpp>
#include <caustica/vk/handles.hpp>

namespace caustica::vk {

class Allocator;

struct ContextOptions {
    // Turns on VK_LAYER_KHRONOS_validation with synchronization validation. The environment
    // variable CAUSTICA_VALIDATE=1 turns it on as well.
    bool validate = false;
    // Empty: automatic (discrete > integrated > virtual > CPU). Digits: the device's index in
    // listDevices(); otherwise a case-insensitive substring of its name.
    std::string device;
    std::string applicationName = "caustica";
    // Extra instance extensions (e.g. what glfwGetRequiredInstanceExtensions names) and device
    // extensions (e.g. VK_KHR_swapchain) for a window; the context throws VulkanError
    // (VK_ERROR_EXTENSION_NOT_PRESENT) when one is missing. Empty by default.
    std::vector<std::string> instanceExtensions;
    std::vector<std::string> deviceExtensions;
    // When set, only the compute queue families it accepts are considered (e.g. those that can
    // draw and present to a window); the context throws DeviceSelectionError when it accepts none.
    std::function<bool(VkInstance, VkPhysicalDevice, std::uint32_t family, const VkQueueFamilyProperties&)>
        acceptQueueFamily;
};

// A physical device as listDevices() and the context describe it.
struct DeviceInfo {
    std::uint32_t index = 0;
    std::string name;
    VkPhysicalDeviceType type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
    std::uint32_t apiVersion = 0;
    std::string driver;              // driver name and info, e.g. "llvmpipe: Mesa 22.3.6"
    std::uint64_t deviceLocalBytes = 0;
    bool suitable = false;           // Vulkan 1.3, a compute queue, maintenance4, synchronization2
    std::string unsuitableBecause;   // empty when suitable
};

const char* deviceTypeName(VkPhysicalDeviceType type);
// "Vulkan 1.3.238"
std::string versionString(std::uint32_t apiVersion);
// One line: "[0] llvmpipe (LLVM 15.0.6, 256 bits) (cpu, Vulkan 1.3.230, llvmpipe: Mesa 22.3.6)".
std::string describe(const DeviceInfo& device);

// Every Vulkan physical device the loader finds, with a bare instance (no validation).
std::vector<DeviceInfo> listDevices();

// Position in `devices` of the one chosen automatically (the first suitable of the best type:
// discrete GPU > integrated > virtual > CPU), or -1 when none is suitable.
int preferredDevice(const std::vector<DeviceInfo>& devices);

// Warnings and errors reported through VK_EXT_debug_utils while validation is on.
struct ValidationMessage {
    VkDebugUtilsMessageSeverityFlagBitsEXT severity;
    std::string id;    // e.g. "SYNC-HAZARD-READ-AFTER-WRITE" or a VUID
    std::string text;  // the full message
};

class Context {
public:
    explicit Context(const ContextOptions& options = {});
    ~Context();
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;

    VkInstance instance() const noexcept { return instance_; }
    VkPhysicalDevice physicalDevice() const noexcept { return physical_; }
    VkDevice device() const noexcept { return device_; }
    VkQueue queue() const noexcept { return queue_; }
    std::uint32_t queueFamily() const noexcept { return queueFamily_; }
    const DeviceInfo& deviceInfo() const noexcept { return info_; }
    const VkPhysicalDeviceProperties& properties() const noexcept { return properties_; }
    const VkPhysicalDeviceLimits& limits() const noexcept { return properties_.limits; }
    const VkPhysicalDeviceMemoryProperties& memoryProperties() const noexcept { return memory_; }
    // The largest single allocation the device allows (Vulkan 1.1 maintenance3).
    VkDeviceSize maxMemoryAllocationSize() const noexcept { return maxAllocation_; }
    Allocator& allocator() noexcept { return *allocator_; }

    // Timestamps on the compute queue: unsupported when the queue has no valid timestamp bits.
    bool timestampsSupported() const noexcept { return timestampValidBits_ > 0; }
    std::uint32_t timestampValidBits() const noexcept { return timestampValidBits_; }
    double timestampPeriodNs() const noexcept { return properties_.limits.timestampPeriod; }

    // VK_EXT_memory_budget: what this process may still allocate from `heap` (bytes); without the
    // extension, the heap's size.
    bool memoryBudgetSupported() const noexcept { return memoryBudget_; }
    VkDeviceSize heapBudget(std::uint32_t heap) const;

    // VK_EXT_shader_atomic_float's shaderBufferFloat32AtomicAdd (the forward light transport).
    bool atomicFloatAddSupported() const noexcept { return atomicFloatAdd_; }
    bool validationEnabled() const noexcept { return validation_; }
    // VK_EXT_debug_utils: object names for validation messages and debuggers.
    bool debugUtilsEnabled() const noexcept { return debugUtils_; }
    // Command labels around the sweep's sections, for RenderDoc or Nsight: with validation on, or
    // CAUSTICA_DEBUG_LABELS=1 (on CPU drivers every label is a command the driver runs).
    bool debugLabelsEnabled() const noexcept { return debugLabels_; }
    bool synchronizationValidationEnabled() const noexcept { return syncValidation_; }
    std::vector<ValidationMessage> validationMessages() const;
    std::size_t validationMessageCount() const;
    void clearValidationMessages();

    // Gives `handle` a debug name (shown in validation messages and debuggers); a no-op without
    // VK_EXT_debug_utils.
    void setName(VkObjectType type, std::uint64_t handle, const std::string& name) const;
    template <class Handle>
    void name(Handle handle, VkObjectType type, const std::string& name) const {
        setName(type, reinterpret_cast<std::uint64_t>(handle), name);
    }

    // Submits one command buffer and waits for it with a timeout; throws VulkanError
    // (VK_TIMEOUT, VK_ERROR_DEVICE_LOST, ...) instead of hanging.
    void submitAndWait(VkCommandBuffer commands, VkFence fence,
                       std::chrono::milliseconds timeout = kDefaultTimeout) const;
    static constexpr std::chrono::milliseconds kDefaultTimeout{60000};
    static constexpr std::chrono::milliseconds kCpuTimeout{600000};  // CPU drivers, for kDefaultTimeout

    // Called by the messenger; public only for the C callback.
    void recordMessage(ValidationMessage message);

private:
    // The constructor's steps, in order.
    void createInstance(const ContextOptions& options);
    void choosePhysicalDevice(const ContextOptions& options);
    void chooseQueueFamily(const ContextOptions& options);
    void createDevice(const ContextOptions& options);

    bool validation_ = false;
    bool syncValidation_ = false;
    bool debugUtils_ = false;
    bool debugLabels_ = false;
    bool memoryBudget_ = false;
    bool atomicFloatAdd_ = false;
    VkInstance instance_ = VK_NULL_HANDLE;
    UniqueMessenger messenger_;
    VkPhysicalDevice physical_ = VK_NULL_HANDLE;
    DeviceInfo info_;
    VkPhysicalDeviceProperties properties_{};
    VkPhysicalDeviceMemoryProperties memory_{};
    VkDeviceSize maxAllocation_ = 0;
    std::uint32_t queueFamily_ = 0;
    std::uint32_t timestampValidBits_ = 0;
    VkDevice device_ = VK_NULL_HANDLE;
    VkQueue queue_ = VK_NULL_HANDLE;
    std::unique_ptr<Allocator> allocator_;

    mutable std::mutex messagesMutex_;
    std::vector<ValidationMessage> messages_;
};

}  // namespace caustica::vk
