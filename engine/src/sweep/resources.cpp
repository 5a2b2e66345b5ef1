// The sweep's sizes and the checks of them against the device (renderer.hpp: sweepSize,
// estimateMemory, checkResources, fitReceiverDeposits), before anything is allocated.
#include "sweep/resources.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include <fmt/format.h>

#include <caustica/bindings.hpp>
#include <caustica/vk/context.hpp>

namespace caustica {

namespace {

template <class T>
std::uint64_t arrayBytes(const std::vector<T>& v) {
    return std::max<std::uint64_t>(kMinBuffer, std::uint64_t(v.size()) * sizeof(T));
}

std::string gib(std::uint64_t bytes) { return fmt::format("{:.2f} GiB", double(bytes) / double(1ull << 30)); }

}  // namespace

void ensureStorageBuffer(vk::Context& context, SweepLayout& layout, std::optional<vk::Buffer>& buffer,
                         std::uint32_t binding, VkDeviceSize bytes, VkBufferUsageFlags extraUsage) {
    if (!buffer || buffer->size() != bytes) {
        buffer.reset();
        buffer.emplace(context, bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | extraUsage, vk::MemoryUse::DeviceLocal,
                       sweepBinding(binding).name);
    }
    layout.bind(binding, *buffer);
}

SweepSize sweepSize(const gpu::FrameParams& frame, const PackedScene& packed) {
    SweepSize s;
    s.width = frame.width;
    s.height = frame.height;
    s.lightWidth = frame.lightWidth;
    s.lightHeight = frame.lightHeight;
    s.lights = frame.lightCount;
    s.planes = std::uint32_t(std::max(1.0f, std::round(frame.planeCount)));
    s.transport = lightTransportOf(frame);
    // Deposits with the forward transport, where the lights make them (makeFrameParams: the
    // scene's `deposits` and a grid fine enough for the bounds).
    bool deposits = false;
    for (std::uint32_t l = 0; l < s.lights; ++l) deposits = deposits || frame.lights[l].deposits > 0.5f;
    s.receiverSlots = keepsLightRays(s) && deposits ? packed.receiverSlots : 0u;
    s.bufferBytes[gpu::BINDING_FRAME] = sizeof(gpu::FrameParams);
    s.bufferBytes[gpu::BINDING_SHAPES] = arrayBytes(packed.shapes);
    s.bufferBytes[gpu::BINDING_PERTURBATIONS] = arrayBytes(packed.perturbations);
    s.bufferBytes[gpu::BINDING_NODES] = arrayBytes(packed.nodes);
    s.bufferBytes[gpu::BINDING_OBJECTS] = arrayBytes(packed.objects);
    s.bufferBytes[gpu::BINDING_MATERIALS] = arrayBytes(packed.materials);
    s.bufferBytes[6] = arrayBytes(packed.meshNodes);
    s.bufferBytes[7] = arrayBytes(packed.meshTriangles);
    s.bufferBytes[8] = arrayBytes(packed.meshShading);
    s.bufferBytes[9] = arrayBytes(packed.meshMaterials);
    s.bufferBytes[10] = arrayBytes(packed.meshTexels);
    s.bufferBytes[11] = arrayBytes(packed.transfer);
    return s;
}

// The splat targets of the forward light transport and the receivers' deposits:
// LIGHT_FLUX_CHANNELS floats per texel, light and (1 + receiver slots).
VkDeviceSize lightFluxBytes(const SweepSize& s) {
    return gpu::LIGHT_FLUX_HEADER * sizeof(float) + VkDeviceSize(gpu::LIGHT_FLUX_CHANNELS) * sizeof(float) *
                                                        s.lightWidth * s.lightHeight * std::max<std::uint32_t>(1, s.lights) *
                                                        (1 + s.receiverSlots);
}

// The forward transport's light rays on one plane: one per texel and light (two such buffers, for
// even and odd planes; the backward transport binds token buffers).
VkDeviceSize lightRayBytes(const SweepSize& s) {
    if (!keepsLightRays(s)) return sizeof(gpu::vec4);
    return VkDeviceSize(gpu::LIGHT_RAY_VEC4S) * sizeof(gpu::vec4) * s.lightWidth * s.lightHeight *
           std::max<std::uint32_t>(1, s.lights);
}

// The view rays' light records: VIEW_RECORD_VEC4S vec4s per record, a pool of `viewRecords`.
VkDeviceSize viewRecordBytes(const SweepSize& s) {
    return std::max<VkDeviceSize>(kMinBuffer, VkDeviceSize(gpu::VIEW_RECORD_VEC4S) * sizeof(gpu::vec4) * s.viewRecords);
}
// Their index: the header, three words per plane, a list head per pixel, a link and a sorted
// slot per record.
VkDeviceSize recordIndexBytes(const SweepSize& s) {
    const std::uint64_t pixels = s.viewRecords > 0 ? std::uint64_t(s.width) * s.height : 0;
    return sizeof(std::uint32_t) * (gpu::RECORD_INDEX_HEADER + 3ull * s.planes + pixels + 2ull * s.viewRecords);
}
// The light queues (light_classify.comp): a count per light, plane and queue, and per light and
// queue a ray id per texel of the grid (the forward transport only); and their indirect dispatches.
VkDeviceSize lightQueueBytes(const SweepSize& s) {
    if (!keepsLightRays(s)) return kMinBuffer;
    const std::uint64_t lights = std::max<std::uint32_t>(1, s.lights);
    return sizeof(std::uint32_t) * gpu::LIGHT_QUEUES * lights *
           (std::uint64_t(std::max(1u, s.planes)) + std::uint64_t(s.lightWidth) * s.lightHeight);
}
VkDeviceSize lightQueueDispatchBytes(const SweepSize& s) {
    return 3ull * sizeof(std::uint32_t) * gpu::LIGHT_QUEUES * std::max<std::uint32_t>(1, s.lights) * std::max(1u, s.planes);
}

// One indirect dispatch (x, y, z) per plane.
VkDeviceSize recordDispatchBytes(const SweepSize& s) { return 3ull * sizeof(std::uint32_t) * std::max(1u, s.planes); }

bool isTransparentObject(const PackedScene& packed, const gpu::GpuObject& o) {
    return packed.materials[o.material].ior > 0.0f;
}

// Whether some receiver (opaque object) looks some light up on the planes: a light without
// deposits, or a receiver beyond the deposit slots.
bool receiversLookLightUp(const gpu::FrameParams& frame, const PackedScene& packed, const SweepSize& s) {
    bool every = true;  // every light deposits
    for (std::uint32_t l = 0; l < s.lights; ++l) every = every && frame.lights[l].deposits > 0.5f && s.receiverSlots > 0;
    for (const gpu::GpuObject& o : packed.objects)
        if (!isTransparentObject(packed, o) && (!every || o.receiverSlot == 0 || o.receiverSlot > s.receiverSlots)) return true;
    return false;
}

namespace {
// The most memory the in-scattering records of the view rays take (all pixels together): one per
// plane step inside a medium where that fits, one per few plane steps beyond.
constexpr std::uint64_t kMediumRecordBytes = 256ull << 20;

// The in-scattering records a view ray per plane step would leave at most: per scattering
// object, the pixels its box covers on the screen (all, where the eye is inside or behind a
// corner) times the planes its box spans, two more.
std::uint64_t mediumRecordsWanted(const gpu::FrameParams& frame, const PackedScene& packed, const SweepSize& s) {
    if (s.lights == 0) return 0;
    const glm::vec3 eye = frame.eye, fwd = frame.forward, right = frame.right, up = frame.up;
    std::uint64_t wanted = 0;
    for (const gpu::GpuObject& o : packed.objects) {
        const glm::vec3 sigma = packed.materials[o.material].scattering;
        if (!isTransparentObject(packed, o) || !(sigma.x > 0.0f || sigma.y > 0.0f || sigma.z > 0.0f)) continue;
        float x0 = 1.0f, x1 = -1.0f, y0 = 1.0f, y1 = -1.0f, z0 = 3.0e38f, z1 = -3.0e38f;
        bool behind = false;
        for (int c = 0; c < 8; ++c) {
            const glm::vec3 corner(c & 1 ? o.boxMax.x : o.boxMin.x, c & 2 ? o.boxMax.y : o.boxMin.y,
                                   c & 4 ? o.boxMax.z : o.boxMin.z);
            const glm::vec3 w = corner - eye;
            const float z = glm::dot(w, fwd);
            z0 = std::min(z0, z);
            z1 = std::max(z1, z);
            if (z <= 1e-6f) {
                behind = true;
                continue;
            }
            const float x = glm::dot(w, right) / (z * frame.tanHalfFov * frame.aspect), y = glm::dot(w, up) / (z * frame.tanHalfFov);
            x0 = std::min(x0, x);
            x1 = std::max(x1, x);
            y0 = std::min(y0, y);
            y1 = std::max(y1, y);
        }
        if (behind) x0 = y0 = -1.0f, x1 = y1 = 1.0f;
        x0 = std::max(x0, -1.0f), y0 = std::max(y0, -1.0f), x1 = std::min(x1, 1.0f), y1 = std::min(y1, 1.0f);
        if (!(x1 > x0 && y1 > y0)) continue;
        const double pixels = std::ceil(double(x1 - x0) * 0.5 * s.width + 1.0) * std::ceil(double(y1 - y0) * 0.5 * s.height + 1.0);
        const double planes = std::min(double(frame.planeCount), double(z1 - z0) / frame.planeSpacing + 2.0);
        wanted += std::uint64_t(std::min(pixels, double(s.width) * s.height) * planes);
    }
    return wanted;
}
}  // namespace

std::uint32_t mediumRecordStride(const gpu::FrameParams& frame, const PackedScene& packed, const SweepSize& s,
                                 VkDeviceSize maxRange) {
    const std::uint64_t wanted = mediumRecordsWanted(frame, packed, s);
    if (wanted == 0) return 0;
    const std::uint64_t record = gpu::VIEW_RECORD_VEC4S * sizeof(gpu::vec4);
    const std::uint64_t others = std::uint64_t(gpu::VIEW_RECORDS_PER_PIXEL) * s.width * s.height;
    const std::uint64_t budget = std::min<std::uint64_t>(kMediumRecordBytes, maxRange) / record;
    // Where one buffer cannot even hold the other records' pool, the media take half of it (the
    // records are taken first come; the ones beyond are counted).
    const std::uint64_t room = std::max<std::uint64_t>(budget > others ? budget - others : budget / 2, 1);
    return std::uint32_t(std::min<std::uint64_t>((wanted + room - 1) / room, std::max<std::uint64_t>(1, std::uint64_t(frame.planeCount))));
}

// The pool of light records: where the view rays look some light up (a highlight on a
// transparent object, a receiver that looks the light up), VIEW_RECORDS_PER_PIXEL per pixel, as
// many as one storage buffer holds on the device (`maxRange`); none otherwise.
std::uint32_t viewRecordPool(const gpu::FrameParams& frame, const PackedScene& packed, const SweepSize& s,
                                    VkDeviceSize maxRange) {
    if (s.lights == 0) return 0;
    const bool glass = std::any_of(packed.objects.begin(), packed.objects.end(),
                                   [&](const gpu::GpuObject& o) { return isTransparentObject(packed, o); });
    if (!glass && !receiversLookLightUp(frame, packed, s)) return 0;
    std::uint64_t wanted = std::uint64_t(gpu::VIEW_RECORDS_PER_PIXEL) * s.width * s.height;
    if (frame.mediumStride > 0.0f) {  // the in-scattering records (mediumRecordStride)
        const auto stride = std::uint64_t(frame.mediumStride);
        wanted += (mediumRecordsWanted(frame, packed, s) + stride - 1) / stride;
    }
    const std::uint64_t fits = maxRange / (gpu::VIEW_RECORD_VEC4S * sizeof(gpu::vec4));
    return std::uint32_t(std::min<std::uint64_t>({wanted, fits, 0xFFFFFFFFull / 4}));
}

MemoryEstimate estimateMemory(const SweepSize& s) {
    MemoryEstimate m;
    const std::uint64_t pixels = std::uint64_t(s.width) * s.height;
    const std::uint64_t lightLayers = 2ull * std::max<std::uint32_t>(1, s.lights);
    m.viewImages = 4 * pixels * kTexel;
    m.lightImages = 2 * std::uint64_t(s.lightWidth) * s.lightHeight * lightLayers * kTexel;
    for (auto b : s.bufferBytes) m.buffers += b;
    m.readback = pixels * kTexel;
    m.viewRecords = viewRecordBytes(s) + recordIndexBytes(s) + recordDispatchBytes(s);
    m.buffers += lightFluxBytes(s) + 2 * lightRayBytes(s) + m.viewRecords + lightQueueBytes(s) + lightQueueDispatchBytes(s);
    return m;
}

static std::string bigSideOf(const SweepSize& s) { return s.width >= s.height ? "width" : "height"; }

void checkResources(const vk::Context& context, const SweepSize& s) {
    const VkPhysicalDeviceLimits& limits = context.limits();
    const std::string device = context.deviceInfo().name;
    const std::uint32_t maxDim = limits.maxImageDimension2D;
    const char* howTo = "(--set KEY=VALUE on the command line, or the scene's render block)";

    if (s.width == 0 || s.height == 0)
        throw ResourceError(s.width == 0 ? "width" : "height", "the image is empty: width and height must be positive");
    if (s.width > maxDim)
        throw ResourceError("width", fmt::format("image width {} exceeds {}'s maxImageDimension2D ({}); lower `width` {}",
                                                 s.width, device, maxDim, howTo));
    if (s.height > maxDim)
        throw ResourceError("height", fmt::format("image height {} exceeds {}'s maxImageDimension2D ({}); lower `height` {}",
                                                  s.height, device, maxDim, howTo));
    if (s.lightWidth > maxDim || s.lightHeight > maxDim)
        throw ResourceError("light_scale",
                            fmt::format("light grid {}x{} exceeds {}'s maxImageDimension2D ({}); lower `light_scale` {}",
                                        s.lightWidth, s.lightHeight, device, maxDim, howTo));
    const std::uint32_t layers = 2 * std::max<std::uint32_t>(1, s.lights);
    if (layers > limits.maxImageArrayLayers)
        throw ResourceError("lights", fmt::format("{} lights need {} image layers, {} allows {}; use fewer lights",
                                                  s.lights, layers, device, limits.maxImageArrayLayers));
    // The meshes' buffers (kSceneInputs 6-10): a model too large for the device.
    constexpr std::size_t kMeshInputsEnd = 11;
    std::uint64_t meshBytes = 0;
    for (std::size_t i = 6; i < kMeshInputsEnd; ++i) meshBytes += s.bufferBytes[i];
    const std::uint64_t meshTriangles = s.bufferBytes[7] / sizeof(gpu::GpuTriangle);
    auto tooLargeMeshes = [&](const std::string& limit) {
        return ResourceError("meshes", fmt::format("the meshes' {} triangles need {} of buffers on the device, more than {} "
                                                   "{}; use models with fewer triangles",
                                                   meshTriangles, gib(meshBytes), device, limit));
    };
    for (std::size_t i = 6; i < kMeshInputsEnd; ++i)
        if (s.bufferBytes[i] > limits.maxStorageBufferRange)
            throw tooLargeMeshes(fmt::format("allows in one storage buffer ({} bytes for the {})", limits.maxStorageBufferRange,
                                             sweepBinding(kSceneInputs[i]).name));
    for (std::size_t i = 0; i < std::size(kSceneInputs); ++i)
        if (s.bufferBytes[i] > limits.maxStorageBufferRange)
            throw ResourceError(sweepBinding(kSceneInputs[i]).setting,
                                fmt::format("the {} need {} bytes, {} allows {} in one storage buffer "
                                            "(maxStorageBufferRange); simplify the scene",
                                            sweepBinding(kSceneInputs[i]).name, s.bufferBytes[i], device,
                                            limits.maxStorageBufferRange));
    if (viewRecordBytes(s) > limits.maxStorageBufferRange || recordIndexBytes(s) > limits.maxStorageBufferRange)
        throw ResourceError(bigSideOf(s),
                            fmt::format("the view rays' light records of a {}x{} image need {} bytes, {} allows {} "
                                        "(maxStorageBufferRange); lower `{}` {}",
                                        s.width, s.height, viewRecordBytes(s), device, limits.maxStorageBufferRange,
                                        bigSideOf(s), howTo));
    for (const auto& [name, bytes] : {std::pair{"light flux", lightFluxBytes(s)}, std::pair{"light rays", lightRayBytes(s)}})
        if (bytes > limits.maxStorageBufferRange)
            throw ResourceError("light_scale",
                                fmt::format("the {} buffer of a {}x{} light grid for {} light(s) needs {} bytes, {} allows "
                                            "{} (maxStorageBufferRange); lower `light_scale` {}",
                                            name, s.lightWidth, s.lightHeight, s.lights, bytes, device,
                                            limits.maxStorageBufferRange, howTo));

    const std::string bigSide = bigSideOf(s);
    const std::uint64_t viewImage = std::uint64_t(s.width) * s.height * kTexel;
    const std::uint64_t lightImage = std::uint64_t(s.lightWidth) * s.lightHeight * layers * kTexel;
    const std::uint64_t maxAlloc = context.maxMemoryAllocationSize();
    if (maxAlloc > 0 && viewImage > maxAlloc)
        throw ResourceError(bigSide, fmt::format("one view image of {}x{} needs {}, more than {}'s largest allocation ({}); "
                                                 "lower `{}` {}",
                                                 s.width, s.height, gib(viewImage), device, gib(maxAlloc), bigSide, howTo));
    if (maxAlloc > 0 && lightImage > maxAlloc)
        throw ResourceError("light_scale",
                            fmt::format("one light image of {}x{}x{} needs {}, more than {}'s largest allocation ({}); "
                                        "lower `light_scale` {}",
                                        s.lightWidth, s.lightHeight, layers, gib(lightImage), device, gib(maxAlloc), howTo));

    // Memory per heap: device-local for images and buffers, the readback heap for the copy (the
    // same heap on devices with unified memory).
    const MemoryEstimate m = estimateMemory(s);
    const auto& memory = context.memoryProperties();
    const std::uint32_t deviceType = vk::Allocator::chooseMemoryType(memory, ~0u, vk::MemoryUse::DeviceLocal);
    const std::uint32_t readbackType = vk::Allocator::chooseMemoryType(memory, ~0u, vk::MemoryUse::Readback);
    const std::uint32_t deviceHeap = memory.memoryTypes[deviceType].heapIndex;
    const std::uint32_t readbackHeap = memory.memoryTypes[readbackType].heapIndex;
    std::uint64_t onDeviceHeap = m.deviceBytes() + (deviceHeap == readbackHeap ? m.readback : 0);
    const double usable = 0.9;  // leave room for the driver and other programs
    const auto budget = std::uint64_t(usable * double(context.heapBudget(deviceHeap)));
    if (onDeviceHeap > budget && meshBytes > std::max(m.viewImages, m.lightImages))
        throw tooLargeMeshes(fmt::format("has available in memory heap {} ({}, the whole sweep needing {})", deviceHeap,
                                         gib(budget), gib(onDeviceHeap)));
    if (onDeviceHeap > budget) {
        const std::string setting = m.viewImages >= m.lightImages ? bigSide : "light_scale";
        throw ResourceError(setting,
                            fmt::format("the sweep needs {} (view images {}, light images {}, buffers {}), but {} has "
                                        "{} available in memory heap {}; lower `{}` {}",
                                        gib(onDeviceHeap), gib(m.viewImages), gib(m.lightImages), gib(m.buffers), device,
                                        gib(budget), deviceHeap, setting, howTo));
    }
    if (readbackHeap != deviceHeap) {
        const auto readBudget = std::uint64_t(usable * double(context.heapBudget(readbackHeap)));
        if (m.readback > readBudget)
            throw ResourceError(bigSide, fmt::format("the readback of the image needs {}, host-visible heap {} has {}; "
                                                     "lower `{}` {}",
                                                     gib(m.readback), readbackHeap, gib(readBudget), bigSide, howTo));
    }
}

std::string fitReceiverDeposits(const vk::Context& context, SweepSize& size) {
    if (size.receiverSlots == 0) return {};
    try {
        checkResources(context, size);
        return {};
    } catch (const ResourceError& e) {
        size.receiverSlots = 0;
        return e.what();
    }
}

}  // namespace caustica
