// The shared sweep layout, specialization constants and the pipeline cache.
#include <caustica/vk/pipeline.hpp>
#include "vk_struct.hpp"

#include <bit>
#include <cstring>

#include <fmt/format.h>

#include <caustica_shared.h>

namespace caustica::vk {

SpecConstants& SpecConstants::setBits(std::uint32_t id, std::uint32_t bits) {
    entries_[id] = bits;
    return *this;
}
SpecConstants& SpecConstants::set(std::uint32_t id, std::uint32_t value) { return setBits(id, value); }
SpecConstants& SpecConstants::set(std::uint32_t id, std::int32_t value) { return setBits(id, std::bit_cast<std::uint32_t>(value)); }
SpecConstants& SpecConstants::set(std::uint32_t id, float value) { return setBits(id, std::bit_cast<std::uint32_t>(value)); }
SpecConstants& SpecConstants::set(std::uint32_t id, bool value) { return setBits(id, value ? VK_TRUE : VK_FALSE); }

const VkSpecializationInfo* SpecConstants::info() const {
    if (entries_.empty()) return nullptr;
    map_.clear();
    data_.clear();
    for (auto [id, bits] : entries_) {
        map_.push_back({id, std::uint32_t(data_.size() * sizeof(std::uint32_t)), sizeof(std::uint32_t)});
        data_.push_back(bits);
    }
    info_.mapEntryCount = std::uint32_t(map_.size());
    info_.pMapEntries = map_.data();
    info_.dataSize = data_.size() * sizeof(std::uint32_t);
    info_.pData = data_.data();
    return &info_;
}

std::string SpecConstants::key() const {
    std::string k;
    for (auto [id, bits] : entries_) k += fmt::format("{}={:08x};", id, bits);
    return k;
}

// ---------------------------------------------------------------------------------------------

std::uint32_t SweepLayout::pushBytes() { return sizeof(gpu::SweepPush); }

namespace {
// The kind of each binding of the sweep's set (caustica_shared.h numbers them): the light and view
// images, the frame's and the scene's uniform buffers, and storage buffers for the rest.
VkDescriptorType descriptorType(std::uint32_t binding) {
    if (binding >= gpu::BINDING_LIGHT_INTENSITY && binding <= gpu::BINDING_VIEW_THROUGHPUT)
        return VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
    if (binding == gpu::BINDING_FRAME || (binding >= gpu::BINDING_SHAPES_UBO && binding <= gpu::BINDING_MATERIALS_UBO))
        return VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
    return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
}
bool isImageBinding(std::uint32_t binding) { return descriptorType(binding) == VK_DESCRIPTOR_TYPE_STORAGE_IMAGE; }
constexpr std::uint32_t kBindingCount = gpu::BINDING_COUNT;
static_assert(kBindingCount == 26);
static_assert(gpu::BINDING_LIGHT_INTENSITY == 6 && gpu::BINDING_VIEW_POSITION == 8);
}  // namespace

SweepLayout::SweepLayout(Context& context) : context_(&context) {
    std::vector<VkDescriptorSetLayoutBinding> bindings;
    for (std::uint32_t b = 0; b < kBindingCount; ++b) {
        VkDescriptorSetLayoutBinding binding{};
        binding.binding = b;
        binding.descriptorType = descriptorType(b);
        binding.descriptorCount = 1;
        binding.stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
        bindings.push_back(binding);
    }
    auto setInfo = make<VkDescriptorSetLayoutCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO);
    setInfo.bindingCount = kBindingCount;
    setInfo.pBindings = bindings.data();
    VkDescriptorSetLayout setLayout = VK_NULL_HANDLE;
    VK_CHECK(vkCreateDescriptorSetLayout(context.device(), &setInfo, nullptr, &setLayout));
    setLayout_ = UniqueDescriptorSetLayout(context.device(), setLayout);
    context.name(setLayout, VK_OBJECT_TYPE_DESCRIPTOR_SET_LAYOUT, "sweep set layout");

    VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, pushBytes()};
    auto layoutInfo = make<VkPipelineLayoutCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO);
    layoutInfo.setLayoutCount = 1;
    layoutInfo.pSetLayouts = &setLayout;
    layoutInfo.pushConstantRangeCount = 1;
    layoutInfo.pPushConstantRanges = &range;
    VkPipelineLayout pipelineLayout = VK_NULL_HANDLE;
    VK_CHECK(vkCreatePipelineLayout(context.device(), &layoutInfo, nullptr, &pipelineLayout));
    pipelineLayout_ = UniquePipelineLayout(context.device(), pipelineLayout);
    context.name(pipelineLayout, VK_OBJECT_TYPE_PIPELINE_LAYOUT, "sweep pipeline layout");

    VkDescriptorPoolSize sizes[] = {
        {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 0},
        {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 0},
        {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 0},
    };
    for (std::uint32_t b = 0; b < kBindingCount; ++b)
        for (auto& size : sizes)
            if (size.type == descriptorType(b)) size.descriptorCount++;
    auto poolInfo = make<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
    poolInfo.maxSets = 1;
    poolInfo.poolSizeCount = 3;
    poolInfo.pPoolSizes = sizes;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    VK_CHECK(vkCreateDescriptorPool(context.device(), &poolInfo, nullptr, &pool));
    pool_ = UniqueDescriptorPool(context.device(), pool);
    context.name(pool, VK_OBJECT_TYPE_DESCRIPTOR_POOL, "sweep descriptor pool");

    auto alloc = make<VkDescriptorSetAllocateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO);
    alloc.descriptorPool = pool;
    alloc.descriptorSetCount = 1;
    alloc.pSetLayouts = &setLayout;
    VK_CHECK(vkAllocateDescriptorSets(context.device(), &alloc, &set_));
    context.name(set_, VK_OBJECT_TYPE_DESCRIPTOR_SET, "sweep descriptor set");
}

void SweepLayout::bind(std::uint32_t binding, const Buffer& buffer) {
    if (binding >= kBindingCount || isImageBinding(binding))
        throw std::invalid_argument(fmt::format("binding {} is not a buffer binding", binding));
    VkDescriptorBufferInfo info{buffer.get(), 0, VK_WHOLE_SIZE};
    auto write = make<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
    write.dstSet = set_;
    write.dstBinding = binding;
    write.descriptorCount = 1;
    write.descriptorType = descriptorType(binding);
    write.pBufferInfo = &info;
    vkUpdateDescriptorSets(context_->device(), 1, &write, 0, nullptr);
}

void SweepLayout::bind(std::uint32_t binding, const Image& image) {
    if (binding >= kBindingCount || !isImageBinding(binding))
        throw std::invalid_argument(fmt::format("binding {} is not a storage image binding", binding));
    const bool wantArray = binding <= gpu::BINDING_LIGHT_DIRECTION;  // image2DArray in the shaders
    if (image.arrayView() != wantArray)
        throw std::invalid_argument(fmt::format("binding {} needs a {} image, '{}' is not one", binding,
                                                wantArray ? "2D array" : "2D", image.name()));
    VkDescriptorImageInfo info{VK_NULL_HANDLE, image.view(), VK_IMAGE_LAYOUT_GENERAL};
    auto write = make<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
    write.dstSet = set_;
    write.dstBinding = binding;
    write.descriptorCount = 1;
    write.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
    write.pImageInfo = &info;
    vkUpdateDescriptorSets(context_->device(), 1, &write, 0, nullptr);
}

// ---------------------------------------------------------------------------------------------

PipelineCache::PipelineCache(Context& context, VkPipelineLayout layout) : context_(&context), layout_(layout) {}

VkShaderModule PipelineCache::module(const ShaderCode& shader) {
    auto it = modules_.find(shader.name);
    if (it != modules_.end()) return it->second.get();
    auto info = make<VkShaderModuleCreateInfo>(VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO);
    info.codeSize = shader.words.size_bytes();
    info.pCode = shader.words.data();
    VkShaderModule handle = VK_NULL_HANDLE;
    VK_CHECK(vkCreateShaderModule(context_->device(), &info, nullptr, &handle));
    context_->name(handle, VK_OBJECT_TYPE_SHADER_MODULE, shader.name);
    return modules_.emplace(shader.name, UniqueShaderModule(context_->device(), handle)).first->second.get();
}

VkPipeline PipelineCache::get(const ShaderCode& shader, const SpecConstants& constants) {
    const std::string key = shader.name + "|" + constants.key();
    auto it = pipelines_.find(key);
    if (it != pipelines_.end()) return it->second.get();

    auto info = make<VkComputePipelineCreateInfo>(VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO);
    info.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    info.stage.module = module(shader);
    info.stage.pName = "main";
    info.stage.pSpecializationInfo = constants.info();
    info.layout = layout_;
    VkPipeline handle = VK_NULL_HANDLE;
    VK_CHECK(vkCreateComputePipelines(context_->device(), VK_NULL_HANDLE, 1, &info, nullptr, &handle));
    created_++;
    context_->name(handle, VK_OBJECT_TYPE_PIPELINE,
                   constants.empty() ? shader.name : shader.name + " [" + constants.key() + "]");
    return pipelines_.emplace(key, UniquePipeline(context_->device(), handle)).first->second.get();
}

}  // namespace caustica::vk
