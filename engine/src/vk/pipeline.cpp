// Descriptor layouts from binding tables, specialization constants and the pipeline cache.
#include <caustica/vk/pipeline.hpp>
#include "vk/struct.hpp"

#include <algorithm>
#include <bit>
#include <cstring>

#include <fmt/format.h>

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

namespace {
VkDescriptorType descriptorType(BindingKind kind) {
    switch (kind) {
        case BindingKind::UniformBuffer: return VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
        case BindingKind::StorageBuffer: return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        case BindingKind::StorageImage:
        case BindingKind::StorageImageArray: return VK_DESCRIPTOR_TYPE_STORAGE_IMAGE;
    }
    return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
}
bool isImage(BindingKind kind) { return kind == BindingKind::StorageImage || kind == BindingKind::StorageImageArray; }
}  // namespace

DescriptorLayout::DescriptorLayout(Context& context, std::span<const BindingSpec> table, std::uint32_t pushBytes,
                                   const std::string& name)
    : context_(&context), table_(table.begin(), table.end()), pushBytes_(pushBytes) {
    VkDevice device = context.device();
    std::vector<VkDescriptorSetLayoutBinding> bindings;
    std::vector<VkDescriptorPoolSize> sizes;
    for (const BindingSpec& row : table_) {
        VkDescriptorSetLayoutBinding binding{};
        binding.binding = row.binding;
        binding.descriptorType = descriptorType(row.kind);
        binding.descriptorCount = 1;
        binding.stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
        bindings.push_back(binding);
        auto size = std::find_if(sizes.begin(), sizes.end(),
                                 [&](const VkDescriptorPoolSize& p) { return p.type == binding.descriptorType; });
        if (size == sizes.end()) sizes.push_back({binding.descriptorType, 1});
        else size->descriptorCount++;
    }
    auto setInfo = make<VkDescriptorSetLayoutCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO);
    setInfo.bindingCount = std::uint32_t(bindings.size());
    setInfo.pBindings = bindings.data();
    VkDescriptorSetLayout setLayout = VK_NULL_HANDLE;
    VK_CHECK(vkCreateDescriptorSetLayout(device, &setInfo, nullptr, &setLayout));
    setLayout_ = UniqueDescriptorSetLayout(device, setLayout);
    context.name(setLayout, VK_OBJECT_TYPE_DESCRIPTOR_SET_LAYOUT, name + " set layout");

    VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, pushBytes};
    auto layoutInfo = make<VkPipelineLayoutCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO);
    layoutInfo.setLayoutCount = 1;
    layoutInfo.pSetLayouts = &setLayout;
    layoutInfo.pushConstantRangeCount = 1;
    layoutInfo.pPushConstantRanges = &range;
    VkPipelineLayout pipelineLayout = VK_NULL_HANDLE;
    VK_CHECK(vkCreatePipelineLayout(device, &layoutInfo, nullptr, &pipelineLayout));
    pipelineLayout_ = UniquePipelineLayout(device, pipelineLayout);
    context.name(pipelineLayout, VK_OBJECT_TYPE_PIPELINE_LAYOUT, name + " pipeline layout");

    auto poolInfo = make<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
    poolInfo.maxSets = 1;
    poolInfo.poolSizeCount = std::uint32_t(sizes.size());
    poolInfo.pPoolSizes = sizes.data();
    VkDescriptorPool pool = VK_NULL_HANDLE;
    VK_CHECK(vkCreateDescriptorPool(device, &poolInfo, nullptr, &pool));
    pool_ = UniqueDescriptorPool(device, pool);
    context.name(pool, VK_OBJECT_TYPE_DESCRIPTOR_POOL, name + " descriptor pool");

    auto alloc = make<VkDescriptorSetAllocateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO);
    alloc.descriptorPool = pool;
    alloc.descriptorSetCount = 1;
    alloc.pSetLayouts = &setLayout;
    VK_CHECK(vkAllocateDescriptorSets(device, &alloc, &set_));
    context.name(set_, VK_OBJECT_TYPE_DESCRIPTOR_SET, name + " descriptor set");
}

const BindingSpec& DescriptorLayout::spec(std::uint32_t binding) const {
    for (const BindingSpec& row : table_)
        if (row.binding == binding) return row;
    throw std::invalid_argument(fmt::format("the layout has no binding {}", binding));
}

void DescriptorLayout::bind(std::uint32_t binding, const Buffer& buffer) {
    const BindingSpec& row = spec(binding);
    if (isImage(row.kind)) throw std::invalid_argument(fmt::format("binding {} ({}) is not a buffer binding", binding, row.name));
    VkDescriptorBufferInfo info{buffer.get(), 0, VK_WHOLE_SIZE};
    auto write = make<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
    write.dstSet = set_;
    write.dstBinding = binding;
    write.descriptorCount = 1;
    write.descriptorType = descriptorType(row.kind);
    write.pBufferInfo = &info;
    vkUpdateDescriptorSets(context_->device(), 1, &write, 0, nullptr);
}

void DescriptorLayout::bind(std::uint32_t binding, const Image& image) {
    const BindingSpec& row = spec(binding);
    if (!isImage(row.kind))
        throw std::invalid_argument(fmt::format("binding {} ({}) is not a storage image binding", binding, row.name));
    const bool wantArray = row.kind == BindingKind::StorageImageArray;  // image2DArray in the shaders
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
