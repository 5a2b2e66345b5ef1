// What a sweep's buffers and images need, computed before anything is allocated: their sizes for
// a SweepSize, and which the scene needs at all (the view rays' records, the receivers' lookups).
#pragma once

#include <cstdint>
#include <vector>

#include <caustica/pack.hpp>
#include <caustica/renderer.hpp>
#include <optional>

#include <caustica/bindings.hpp>
#include <caustica/vk/memory.hpp>

namespace caustica {

inline constexpr std::uint64_t kTexel = vk::Image::kTexelBytes;
inline constexpr std::uint64_t kMinBuffer = 16;  // empty arrays still bind a valid buffer

inline bool keepsLightRays(const SweepSize& s) { return s.transport == LightTransportKind::Forward; }

// Bytes of the buffers of the sweep's bindings (caustica_shared.h says what each holds).
VkDeviceSize lightFluxBytes(const SweepSize& s);
VkDeviceSize lightRayBytes(const SweepSize& s);
VkDeviceSize viewRecordBytes(const SweepSize& s);
VkDeviceSize recordIndexBytes(const SweepSize& s);
VkDeviceSize lightQueueBytes(const SweepSize& s);
VkDeviceSize lightQueueDispatchBytes(const SweepSize& s);
VkDeviceSize recordDispatchBytes(const SweepSize& s);

// (Re)creates `buffer` as `bytes` of device-local storage for the sweep's `binding` where its size
// differs, and binds it (every time: another user of the binding may have bound its own).
void ensureStorageBuffer(vk::Context& context, SweepLayout& layout, std::optional<vk::Buffer>& buffer,
                         std::uint32_t binding, VkDeviceSize bytes, VkBufferUsageFlags extraUsage = 0);

bool isTransparentObject(const PackedScene& packed, const gpu::GpuObject& o);
// Whether some receiver (opaque object) looks some light up on the planes: a light without
// deposits, or a receiver beyond the deposit slots.
bool receiversLookLightUp(const gpu::FrameParams& frame, const PackedScene& packed, const SweepSize& s);
// The plane steps one in-scattering record of a view ray covers in a scattering medium
// (FrameParams.mediumStride): 1 where a record per plane step for every pixel a scattering
// object's box covers, over the planes the box spans, fits kMediumRecordBytes and one buffer of
// `maxRange` bytes, more where it would not; 0 where no object scatters or no light shines.
std::uint32_t mediumRecordStride(const gpu::FrameParams& frame, const PackedScene& packed, const SweepSize& s,
                                 VkDeviceSize maxRange);
// The pool of view records the scene needs, as far as one buffer of `maxRange` bytes holds it
// (with frame.mediumStride set: the in-scattering records too).
std::uint32_t viewRecordPool(const gpu::FrameParams& frame, const PackedScene& packed, const SweepSize& s,
                             VkDeviceSize maxRange);

}  // namespace caustica
