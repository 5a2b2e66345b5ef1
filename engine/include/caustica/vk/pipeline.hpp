// Compute pipelines from embedded SPIR-V: descriptor set layouts built from binding tables,
// specialization constants, and a pipeline cache.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include <caustica/vk/context.hpp>
#include <caustica/vk/memory.hpp>

namespace caustica::vk {

// SPIR-V words of one shader, as the build embeds them (caustica/shaders/NAME.h).
struct ShaderCode {
    std::string name;
    std::span<const std::uint32_t> words;
};

// ShaderCode for the shader glsl/NAME.comp; needs #include <caustica/shaders/NAME.h> (a test's
// shader tests/shaders/NAME.comp: <caustica/test_shaders/NAME.h>).
#define CAUSTICA_SHADER(NAME) \
    ::caustica::vk::ShaderCode { #NAME, std::span<const std::uint32_t>(spirv_##NAME) }

// Values for `layout(constant_id = N) const ...` declarations. Every value is 4 bytes (int,
// uint, float, bool as VkBool32).
class SpecConstants {
public:
    SpecConstants& set(std::uint32_t id, std::uint32_t value);
    SpecConstants& set(std::uint32_t id, std::int32_t value);
    SpecConstants& set(std::uint32_t id, float value);
    SpecConstants& set(std::uint32_t id, bool value);

    bool empty() const noexcept { return entries_.empty(); }
    // Valid while this object lives and is not changed.
    const VkSpecializationInfo* info() const;
    // Identical for identical (id, bits) sets, whatever order they were set in.
    std::string key() const;

private:
    SpecConstants& setBits(std::uint32_t id, std::uint32_t bits);
    std::map<std::uint32_t, std::uint32_t> entries_;  // id -> bits, sorted by id
    mutable std::vector<VkSpecializationMapEntry> map_;
    mutable std::vector<std::uint32_t> data_;
    mutable VkSpecializationInfo info_{};
};

// What one binding of a descriptor set holds (as the shaders declare it).
enum class BindingKind : std::uint8_t { UniformBuffer, StorageBuffer, StorageImage, StorageImageArray };

// One row of a layout's binding table: its number (glsl/common/caustica_shared.h, glsl/reference/reference_shared.h),
// what it holds, the debug name of what is bound there, and the scene setting to change where it
// does not fit the device (ResourceError::setting).
struct BindingSpec {
    std::uint32_t binding;
    BindingKind kind;
    const char* name;
    const char* setting;
};

// A descriptor set layout, its pool and its one set, built from a binding table, with a pipeline
// layout of one push-constant range of `pushBytes`.
class DescriptorLayout {
public:
    DescriptorLayout(Context& context, std::span<const BindingSpec> table, std::uint32_t pushBytes,
                     const std::string& name);

    VkDescriptorSetLayout setLayout() const noexcept { return setLayout_.get(); }
    VkPipelineLayout pipelineLayout() const noexcept { return pipelineLayout_.get(); }
    VkDescriptorSet set() const noexcept { return set_; }
    std::uint32_t pushBytes() const noexcept { return pushBytes_; }
    // The table's row of `binding`; std::invalid_argument if the table has none.
    const BindingSpec& spec(std::uint32_t binding) const;

    // Points `binding` at the whole of `buffer` (a buffer binding) or at `image` in GENERAL layout
    // (an image binding, a 2D array for StorageImageArray). Only call while no submitted work
    // uses the set.
    void bind(std::uint32_t binding, const Buffer& buffer);
    void bind(std::uint32_t binding, const Image& image);

private:
    Context* context_;
    std::vector<BindingSpec> table_;
    std::uint32_t pushBytes_;
    UniqueDescriptorSetLayout setLayout_;
    UniquePipelineLayout pipelineLayout_;
    UniqueDescriptorPool pool_;
    VkDescriptorSet set_ = VK_NULL_HANDLE;  // freed with the pool
};

// Compute pipelines of one layout, cached by (shader name, specialization constants).
class PipelineCache {
public:
    PipelineCache(Context& context, VkPipelineLayout layout);

    VkPipeline get(const ShaderCode& shader, const SpecConstants& constants = {});
    std::size_t size() const noexcept { return pipelines_.size(); }
    std::uint64_t created() const noexcept { return created_; }

private:
    VkShaderModule module(const ShaderCode& shader);
    Context* context_;
    VkPipelineLayout layout_;
    std::map<std::string, UniqueShaderModule> modules_;
    std::map<std::string, UniquePipeline> pipelines_;
    std::uint64_t created_ = 0;
};

}  // namespace caustica::vk
