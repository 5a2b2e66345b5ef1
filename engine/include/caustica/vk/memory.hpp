// Device memory behind a small allocator interface (Debian has no Vulkan Memory Allocator), and
// the buffers and rgba32f storage images the sweep uses.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <caustica/vk/handles.hpp>

namespace caustica::vk {

class Context;

// What the memory is for; the allocator picks the memory type from it.
enum class MemoryUse {
    DeviceLocal,  // read and written by shaders; host-visible only where the device has nothing else
    Upload,       // written by the host, read by the device (staging, small constants)
    Readback,     // written by the device, read by the host (prefers host-cached memory)
};

struct Allocation {
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkDeviceSize offset = 0;
    VkDeviceSize size = 0;
    std::uint32_t memoryType = 0;
    void* mapped = nullptr;  // non-null when the memory is host-visible
    bool coherent = false;   // host-coherent: no flush/invalidate needed
};

struct AllocatorStats {
    std::uint64_t allocations = 0;  // live
    std::uint64_t bytes = 0;        // live
    std::uint64_t peakBytes = 0;
};

// Hands out memory for buffers and images. Errors: VulkanError (VK_ERROR_OUT_OF_DEVICE_MEMORY...).
class Allocator {
public:
    virtual ~Allocator() = default;
    virtual Allocation allocate(const VkMemoryRequirements& requirements, MemoryUse use, const std::string& name) = 0;
    virtual void free(const Allocation& allocation) noexcept = 0;
    virtual AllocatorStats stats() const = 0;

    // Index of the best memory type for `use` among `typeBits`; throws when none fits.
    static std::uint32_t chooseMemoryType(const VkPhysicalDeviceMemoryProperties& memory, std::uint32_t typeBits,
                                          MemoryUse use);
};

// One VkDeviceMemory per resource: the sweep holds a dozen long-lived resources, far below
// maxMemoryAllocationCount, so sub-allocation would buy nothing here.
std::unique_ptr<Allocator> makeDedicatedAllocator(Context& context);

class Buffer {
public:
    Buffer() = default;
    Buffer(Context& context, VkDeviceSize size, VkBufferUsageFlags usage, MemoryUse use, const std::string& name);
    ~Buffer();
    Buffer(Buffer&&) noexcept;
    Buffer& operator=(Buffer&&) noexcept;

    VkBuffer get() const noexcept { return buffer_.get(); }
    VkDeviceSize size() const noexcept { return size_; }
    bool hostVisible() const noexcept { return allocation_.mapped != nullptr; }
    void* mapped() const noexcept { return allocation_.mapped; }
    const std::string& name() const noexcept { return name_; }

    // Host access to host-visible memory; flush after writing, invalidate before reading
    // (no-ops on coherent memory).
    void write(const void* data, VkDeviceSize bytes, VkDeviceSize offset = 0);
    void read(void* data, VkDeviceSize bytes, VkDeviceSize offset = 0);

private:
    void destroy() noexcept;
    Context* context_ = nullptr;
    UniqueBuffer buffer_;
    Allocation allocation_;
    VkDeviceSize size_ = 0;
    std::string name_;
};

// An rgba32f storage image (2D, or 2D array with `layers` > 1 or `array`), usable as storage
// image and copy source/destination; shaders see it in VK_IMAGE_LAYOUT_GENERAL.
class Image {
public:
    static constexpr VkFormat kFormat = VK_FORMAT_R32G32B32A32_SFLOAT;
    static constexpr VkDeviceSize kTexelBytes = 16;

    Image() = default;
    Image(Context& context, std::uint32_t width, std::uint32_t height, std::uint32_t layers, bool array,
          const std::string& name);
    ~Image();
    Image(Image&&) noexcept;
    Image& operator=(Image&&) noexcept;

    VkImage get() const noexcept { return image_.get(); }
    VkImageView view() const noexcept { return view_.get(); }
    std::uint32_t width() const noexcept { return width_; }
    std::uint32_t height() const noexcept { return height_; }
    std::uint32_t layers() const noexcept { return layers_; }
    bool arrayView() const noexcept { return array_; }  // the view is VK_IMAGE_VIEW_TYPE_2D_ARRAY
    VkDeviceSize bytes() const noexcept { return VkDeviceSize(width_) * height_ * layers_ * kTexelBytes; }
    const std::string& name() const noexcept { return name_; }

private:
    void destroy() noexcept;
    Context* context_ = nullptr;
    UniqueImage image_;
    Allocation allocation_;
    UniqueImageView view_;
    std::uint32_t width_ = 0, height_ = 0, layers_ = 0;
    bool array_ = false;
    std::string name_;
};

}  // namespace caustica::vk
