// The dedicated allocator, buffers and images.
#include <caustica/vk/memory.hpp>
#include "vk/struct.hpp"

#include <caustica/vk/context.hpp>

#include <cstring>
#include <utility>

#include <fmt/format.h>

namespace caustica::vk {

std::uint32_t Allocator::chooseMemoryType(const VkPhysicalDeviceMemoryProperties& memory, std::uint32_t typeBits,
                                          MemoryUse use) {
    // Required and preferred property flags per use; the best type has every required flag and
    // the most preferred ones, in the order the driver lists them.
    VkMemoryPropertyFlags required = 0, preferred = 0, avoided = 0;
    switch (use) {
        case MemoryUse::DeviceLocal:
            preferred = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
            avoided = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;  // keep host-visible BAR memory for uploads
            break;
        case MemoryUse::Upload:
            required = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
            preferred = VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
            avoided = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
            break;
        case MemoryUse::Readback:
            required = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
            preferred = VK_MEMORY_PROPERTY_HOST_CACHED_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
            avoided = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
            break;
    }
    int best = -1, bestScore = -1;
    for (std::uint32_t i = 0; i < memory.memoryTypeCount; ++i) {
        if (!(typeBits & (1u << i))) continue;
        VkMemoryPropertyFlags flags = memory.memoryTypes[i].propertyFlags;
        if ((flags & required) != required) continue;
        if (flags & VK_MEMORY_PROPERTY_PROTECTED_BIT) continue;
        int score = 4 * __builtin_popcount(flags & preferred) + (((flags & avoided) == 0) ? 1 : 0);
        if (score > bestScore) best = int(i), bestScore = score;
    }
    if (best < 0)
        throw VulkanError(VK_ERROR_OUT_OF_DEVICE_MEMORY, "chooseMemoryType", __FILE__, __LINE__,
                          fmt::format("no memory type fits (allowed types {:#x})", typeBits));
    return std::uint32_t(best);
}

namespace {

class DedicatedAllocator final : public Allocator {
public:
    explicit DedicatedAllocator(Context& context) : context_(context) {}

    Allocation allocate(const VkMemoryRequirements& req, MemoryUse use, const std::string& name) override {
        const auto& memory = context_.memoryProperties();
        Allocation a;
        a.memoryType = chooseMemoryType(memory, req.memoryTypeBits, use);
        a.size = req.size;
        auto info = make<VkMemoryAllocateInfo>(VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO);
        info.allocationSize = req.size;
        info.memoryTypeIndex = a.memoryType;
        VkResult r = vkAllocateMemory(context_.device(), &info, nullptr, &a.memory);
        if (r != VK_SUCCESS)
            throw VulkanError(r, "vkAllocateMemory", __FILE__, __LINE__,
                              fmt::format("{} bytes for '{}'", req.size, name));
        context_.name(a.memory, VK_OBJECT_TYPE_DEVICE_MEMORY, name + " memory");
        VkMemoryPropertyFlags flags = memory.memoryTypes[a.memoryType].propertyFlags;
        a.coherent = (flags & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT) != 0;
        if (flags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) {
            r = vkMapMemory(context_.device(), a.memory, 0, VK_WHOLE_SIZE, 0, &a.mapped);
            if (r != VK_SUCCESS) {
                vkFreeMemory(context_.device(), a.memory, nullptr);
                throw VulkanError(r, "vkMapMemory", __FILE__, __LINE__, name);
            }
        }
        stats_.allocations++;
        stats_.bytes += a.size;
        stats_.peakBytes = std::max(stats_.peakBytes, stats_.bytes);
        return a;
    }

    void free(const Allocation& a) noexcept override {
        if (!a.memory) return;
        // vkFreeMemory unmaps implicitly.
        vkFreeMemory(context_.device(), a.memory, nullptr);
        stats_.allocations--;
        stats_.bytes -= a.size;
    }

    AllocatorStats stats() const override { return stats_; }

private:
    Context& context_;
    AllocatorStats stats_;
};

}  // namespace

std::unique_ptr<Allocator> makeDedicatedAllocator(Context& context) {
    return std::make_unique<DedicatedAllocator>(context);
}

// ---------------------------------------------------------------------------------------------

Buffer::Buffer(Context& context, VkDeviceSize size, VkBufferUsageFlags usage, MemoryUse use, const std::string& name)
    : context_(&context), size_(size), name_(name) {
    auto info = make<VkBufferCreateInfo>(VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO);
    info.size = size;
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    VkBuffer handle = VK_NULL_HANDLE;
    VK_CHECK(vkCreateBuffer(context.device(), &info, nullptr, &handle));
    buffer_ = UniqueBuffer(context.device(), handle);
    context.name(handle, VK_OBJECT_TYPE_BUFFER, name);
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(context.device(), handle, &req);
    allocation_ = context.allocator().allocate(req, use, name);
    VkResult r = vkBindBufferMemory(context.device(), handle, allocation_.memory, allocation_.offset);
    if (r != VK_SUCCESS) {
        destroy();
        throw VulkanError(r, "vkBindBufferMemory", __FILE__, __LINE__, name);
    }
}

Buffer::~Buffer() { destroy(); }

void Buffer::destroy() noexcept {
    buffer_.reset();
    if (context_ && allocation_.memory) context_->allocator().free(allocation_);
    allocation_ = {};
}

Buffer::Buffer(Buffer&& o) noexcept
    : context_(o.context_), buffer_(std::move(o.buffer_)), allocation_(std::exchange(o.allocation_, {})),
      size_(o.size_), name_(std::move(o.name_)) {}

Buffer& Buffer::operator=(Buffer&& o) noexcept {
    if (this != &o) {
        destroy();
        context_ = o.context_;
        buffer_ = std::move(o.buffer_);
        allocation_ = std::exchange(o.allocation_, {});
        size_ = o.size_;
        name_ = std::move(o.name_);
    }
    return *this;
}

void Buffer::write(const void* data, VkDeviceSize bytes, VkDeviceSize offset) {
    if (!allocation_.mapped) throw std::logic_error("Buffer::write: '" + name_ + "' is not host-visible");
    if (offset + bytes > size_) throw std::out_of_range("Buffer::write: past the end of '" + name_ + "'");
    std::memcpy(static_cast<char*>(allocation_.mapped) + offset, data, bytes);
    if (!allocation_.coherent) {
        auto range = make<VkMappedMemoryRange>(VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE);
        range.memory = allocation_.memory;
        range.size = VK_WHOLE_SIZE;
        VK_CHECK(vkFlushMappedMemoryRanges(context_->device(), 1, &range));
    }
}

void Buffer::read(void* data, VkDeviceSize bytes, VkDeviceSize offset) {
    if (!allocation_.mapped) throw std::logic_error("Buffer::read: '" + name_ + "' is not host-visible");
    if (offset + bytes > size_) throw std::out_of_range("Buffer::read: past the end of '" + name_ + "'");
    if (!allocation_.coherent) {
        auto range = make<VkMappedMemoryRange>(VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE);
        range.memory = allocation_.memory;
        range.size = VK_WHOLE_SIZE;
        VK_CHECK(vkInvalidateMappedMemoryRanges(context_->device(), 1, &range));
    }
    std::memcpy(data, static_cast<const char*>(allocation_.mapped) + offset, bytes);
}

// ---------------------------------------------------------------------------------------------

Image::Image(Context& context, std::uint32_t width, std::uint32_t height, std::uint32_t layers, bool array,
             const std::string& name)
    : context_(&context), width_(width), height_(height), layers_(layers), array_(array || layers > 1), name_(name) {
    auto info = make<VkImageCreateInfo>(VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO);
    info.imageType = VK_IMAGE_TYPE_2D;
    info.format = kFormat;
    info.extent = {width, height, 1};
    info.mipLevels = 1;
    info.arrayLayers = layers;
    info.samples = VK_SAMPLE_COUNT_1_BIT;
    info.tiling = VK_IMAGE_TILING_OPTIMAL;
    info.usage = VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    VkImage handle = VK_NULL_HANDLE;
    VK_CHECK(vkCreateImage(context.device(), &info, nullptr, &handle));
    image_ = UniqueImage(context.device(), handle);
    context.name(handle, VK_OBJECT_TYPE_IMAGE, name);
    try {
        VkMemoryRequirements req;
        vkGetImageMemoryRequirements(context.device(), handle, &req);
        allocation_ = context.allocator().allocate(req, MemoryUse::DeviceLocal, name);
        VK_CHECK(vkBindImageMemory(context.device(), handle, allocation_.memory, allocation_.offset));

        auto view = make<VkImageViewCreateInfo>(VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO);
        view.image = handle;
        view.viewType = array_ ? VK_IMAGE_VIEW_TYPE_2D_ARRAY : VK_IMAGE_VIEW_TYPE_2D;
        view.format = kFormat;
        view.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, layers};
        VkImageView viewHandle = VK_NULL_HANDLE;
        VK_CHECK(vkCreateImageView(context.device(), &view, nullptr, &viewHandle));
        view_ = UniqueImageView(context.device(), viewHandle);
        context.name(viewHandle, VK_OBJECT_TYPE_IMAGE_VIEW, name + " view");
    } catch (...) {
        destroy();
        throw;
    }
}

Image::~Image() { destroy(); }

void Image::destroy() noexcept {
    view_.reset();
    image_.reset();
    if (context_ && allocation_.memory) context_->allocator().free(allocation_);
    allocation_ = {};
}

Image::Image(Image&& o) noexcept
    : context_(o.context_), image_(std::move(o.image_)), allocation_(std::exchange(o.allocation_, {})),
      view_(std::move(o.view_)), width_(o.width_), height_(o.height_), layers_(o.layers_), array_(o.array_),
      name_(std::move(o.name_)) {}

Image& Image::operator=(Image&& o) noexcept {
    if (this != &o) {
        destroy();
        context_ = o.context_;
        image_ = std::move(o.image_);
        allocation_ = std::exchange(o.allocation_, {});
        view_ = std::move(o.view_);
        width_ = o.width_;
        height_ = o.height_;
        layers_ = o.layers_;
        array_ = o.array_;
        name_ = std::move(o.name_);
    }
    return *this;
}

}  // namespace caustica::vk
