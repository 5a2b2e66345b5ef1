// The descriptor bindings of the sweep and of the reference renderer, one row per binding: its
// number (glsl/common/caustica_shared.h, glsl/reference/reference_shared.h, which the shaders include), what it
// holds, the debug name of what is bound there, and the setting that sizes it. The layouts,
// pools and sets are built from these tables (vk::DescriptorLayout), and resource errors name
// the setting of the row.
#pragma once

#include <cstdint>
#include <span>

#include <caustica/vk/pipeline.hpp>
#include <reference_shared.h>

namespace caustica {

inline constexpr vk::BindingSpec kSweepBindings[] = {
    {gpu::BINDING_FRAME, vk::BindingKind::UniformBuffer, "frame params", "scene"},
    {gpu::BINDING_SHAPES, vk::BindingKind::StorageBuffer, "shapes", "objects"},
    {gpu::BINDING_PERTURBATIONS, vk::BindingKind::StorageBuffer, "perturbations", "perturbations"},
    {gpu::BINDING_NODES, vk::BindingKind::StorageBuffer, "nodes", "objects"},
    {gpu::BINDING_OBJECTS, vk::BindingKind::StorageBuffer, "objects", "objects"},
    {gpu::BINDING_MATERIALS, vk::BindingKind::StorageBuffer, "materials", "materials"},
    {gpu::BINDING_LIGHT_INTENSITY, vk::BindingKind::StorageImageArray, "light intensity", "light_scale"},
    {gpu::BINDING_LIGHT_DIRECTION, vk::BindingKind::StorageImageArray, "light direction", "light_scale"},
    {gpu::BINDING_VIEW_POSITION, vk::BindingKind::StorageImage, "view position", "width"},
    {gpu::BINDING_VIEW_DIRECTION, vk::BindingKind::StorageImage, "view direction", "width"},
    {gpu::BINDING_VIEW_RADIANCE, vk::BindingKind::StorageImage, "view radiance", "width"},
    {gpu::BINDING_VIEW_THROUGHPUT, vk::BindingKind::StorageImage, "view throughput", "width"},
    {gpu::BINDING_LIGHT_FLUX, vk::BindingKind::StorageBuffer, "light flux", "light_scale"},
    {gpu::BINDING_LIGHT_RAYS, vk::BindingKind::StorageBuffer, "light rays, even planes", "light_scale"},
    {gpu::BINDING_LIGHT_RAYS_ODD, vk::BindingKind::StorageBuffer, "light rays, odd planes", "light_scale"},
    {gpu::BINDING_VIEW_RECORDS, vk::BindingKind::StorageBuffer, "view light records", "width"},
    {gpu::BINDING_RECORD_INDEX, vk::BindingKind::StorageBuffer, "view record index", "width"},
    {gpu::BINDING_RECORD_DISPATCH, vk::BindingKind::StorageBuffer, "view record dispatches", "slices"},
    {gpu::BINDING_LIGHT_PLAN, vk::BindingKind::StorageBuffer, "light plan", "slices"},
    {gpu::BINDING_LIGHT_QUEUE, vk::BindingKind::StorageBuffer, "light queues", "light_scale"},
    {gpu::BINDING_LIGHT_QUEUE_DISPATCH, vk::BindingKind::StorageBuffer, "light queue dispatches", "slices"},
    {gpu::BINDING_SHAPES_UBO, vk::BindingKind::UniformBuffer, "shape uniforms", "objects"},
    {gpu::BINDING_PERTURBATIONS_UBO, vk::BindingKind::UniformBuffer, "perturbation uniforms", "perturbations"},
    {gpu::BINDING_NODES_UBO, vk::BindingKind::UniformBuffer, "node uniforms", "objects"},
    {gpu::BINDING_OBJECTS_UBO, vk::BindingKind::UniformBuffer, "object uniforms", "objects"},
    {gpu::BINDING_MATERIALS_UBO, vk::BindingKind::UniformBuffer, "material uniforms", "materials"},
    {gpu::BINDING_MESH_NODES, vk::BindingKind::StorageBuffer, "mesh hierarchy", "meshes"},
    {gpu::BINDING_MESH_TRIANGLES, vk::BindingKind::StorageBuffer, "mesh triangles", "meshes"},
    {gpu::BINDING_MESH_SHADING, vk::BindingKind::StorageBuffer, "mesh shading", "meshes"},
    {gpu::BINDING_MESH_MATERIALS, vk::BindingKind::StorageBuffer, "mesh materials", "meshes"},
    {gpu::BINDING_MESH_TEXELS, vk::BindingKind::StorageBuffer, "mesh textures", "meshes"},
    {gpu::BINDING_TRANSFER, vk::BindingKind::StorageBuffer, "transfer functions", "materials"},
};

// The reference keeps the scene's bindings 0-5 (every one a storage buffer) and adds its own.
inline constexpr vk::BindingSpec kReferenceBindings[] = {
    {gpu::BINDING_FRAME, vk::BindingKind::StorageBuffer, "reference frame", "scene"},
    {gpu::BINDING_SHAPES, vk::BindingKind::StorageBuffer, "reference shapes", "objects"},
    {gpu::BINDING_PERTURBATIONS, vk::BindingKind::StorageBuffer, "reference perturbations", "perturbations"},
    {gpu::BINDING_NODES, vk::BindingKind::StorageBuffer, "reference nodes", "objects"},
    {gpu::BINDING_OBJECTS, vk::BindingKind::StorageBuffer, "reference objects", "objects"},
    {gpu::BINDING_MATERIALS, vk::BindingKind::StorageBuffer, "reference materials", "materials"},
    {gpu::BINDING_REF_PARAMS, vk::BindingKind::StorageBuffer, "reference params", "scene"},
    {gpu::BINDING_REF_CAMERA, vk::BindingKind::StorageBuffer, "reference camera sums", "width"},
    {gpu::BINDING_REF_SPLAT, vk::BindingKind::StorageBuffer, "reference splat sums", "width"},
    {gpu::BINDING_REF_VISIBLE, vk::BindingKind::StorageBuffer, "reference visible points", "width"},
    {gpu::BINDING_REF_GRID, vk::BindingKind::StorageBuffer, "reference visible-point grid", "width"},
    {gpu::BINDING_MESH_NODES, vk::BindingKind::StorageBuffer, "reference mesh hierarchy", "meshes"},
    {gpu::BINDING_MESH_TRIANGLES, vk::BindingKind::StorageBuffer, "reference mesh triangles", "meshes"},
    {gpu::BINDING_MESH_SHADING, vk::BindingKind::StorageBuffer, "reference mesh shading", "meshes"},
    {gpu::BINDING_MESH_MATERIALS, vk::BindingKind::StorageBuffer, "reference mesh materials", "meshes"},
    {gpu::BINDING_MESH_TEXELS, vk::BindingKind::StorageBuffer, "reference mesh textures", "meshes"},
    {gpu::BINDING_TRANSFER, vk::BindingKind::StorageBuffer, "reference transfer functions", "materials"},
};

// The sweep's table lists every binding once, in order: row b is binding b.
constexpr bool inBindingOrder(std::span<const vk::BindingSpec> table) {
    for (std::size_t b = 0; b < table.size(); ++b)
        if (table[b].binding != b) return false;
    return true;
}
static_assert(std::size(kSweepBindings) == gpu::BINDING_COUNT && inBindingOrder(kSweepBindings));

// The sweep's row of `binding` (< gpu::BINDING_COUNT).
constexpr const vk::BindingSpec& sweepBinding(std::uint32_t binding) { return kSweepBindings[binding]; }

// The sweep's layout: its binding table and push constants (gpu::SweepPush).
class SweepLayout : public vk::DescriptorLayout {
public:
    explicit SweepLayout(vk::Context& context)
        : vk::DescriptorLayout(context, kSweepBindings, sizeof(gpu::SweepPush), "sweep") {}
};

// The reference renderer's layout: its binding table and push constants (gpu::ReferencePush).
class ReferenceLayout : public vk::DescriptorLayout {
public:
    explicit ReferenceLayout(vk::Context& context)
        : vk::DescriptorLayout(context, kReferenceBindings, sizeof(gpu::ReferencePush), "reference") {}
};

}  // namespace caustica
