// The plane sweep (docs: method.md section 3): per plane a light pass for every light, a
// barrier, the view pass, a barrier; light images ping-pong between two layers per light.
#include <caustica/renderer.hpp>
#include "vk_struct.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include <caustica/features.hpp>
#include <caustica/vk/commands.hpp>
#include <caustica/vk/context.hpp>
#include <caustica/vk/memory.hpp>
#include <caustica/vk/pipeline.hpp>

#include <caustica/shaders/light_init.h>
#include <caustica/shaders/light_resolve.h>
#include <caustica/shaders/light_splat.h>
#include <caustica/shaders/light_step.h>
#include <caustica/shaders/view_finish.h>
#include <caustica/shaders/view_init.h>
#include <caustica/shaders/view_step.h>

namespace caustica {

namespace {

constexpr std::uint64_t kTexel = vk::Image::kTexelBytes;
constexpr std::uint64_t kMinBuffer = 16;  // empty arrays still bind a valid buffer

template <class T>
std::uint64_t arrayBytes(const std::vector<T>& v) {
    return std::max<std::uint64_t>(kMinBuffer, std::uint64_t(v.size()) * sizeof(T));
}

std::string gib(std::uint64_t bytes) { return fmt::format("{:.2f} GiB", double(bytes) / double(1ull << 30)); }

// Most planes one submission may hold, and the timestamps per-pass timing needs for them: one at
// the start, one after the initialisation's light and view parts, two per plane, one at the end.
constexpr int kMaxPlanesPerSubmission = 4096;
constexpr std::uint32_t kPassQueries = 2 * kMaxPlanesPerSubmission + 4;

// The planes the light and view steps must sweep (inclusive), from the depth range of the
// objects' boxes: the plane just in front of the nearest box (the light is initialised one plane
// earlier, where nothing has met it yet) to one plane behind the farthest.
std::pair<int, int> occupiedPlanes(const gpu::FrameParams& frame, const PackedScene& packed, int planes) {
    const glm::dvec3 eye(frame.eye), forward(frame.forward);
    double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
    for (const auto& o : packed.objects) {
        if (o.boxMin.x > o.boxMax.x || o.boxMin.y > o.boxMax.y || o.boxMin.z > o.boxMax.z) continue;
        for (int i = 0; i < 8; ++i) {
            const glm::dvec3 c((i & 1) ? o.boxMax.x : o.boxMin.x, (i & 2) ? o.boxMax.y : o.boxMin.y,
                               (i & 4) ? o.boxMax.z : o.boxMin.z);
            const double z = glm::dot(c - eye, forward);
            zmin = std::min(zmin, z);
            zmax = std::max(zmax, z);
        }
    }
    if (!(zmin <= zmax)) return {1, 0};  // no object inside the bounds: nothing to sweep
    const double z0 = frame.sweep.x, dz = frame.sweep.y;
    if (!(dz > 0.0)) return {1, planes - 1};
    const double front = std::floor((zmin - z0) / dz) - 1.0, back = std::ceil((zmax - z0) / dz) + 1.0;
    const int first = int(std::clamp(front, 1.0, double(planes)));
    const int last = int(std::clamp(back, 0.0, double(planes - 1)));
    return {first, last};
}

// Texels x0 <= x < x1, y0 <= y < y1 of a light grid.
struct TexelRect {
    std::uint32_t x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    std::uint64_t area() const { return std::uint64_t(x1 - x0) * std::uint64_t(y1 - y0); }
    bool empty() const { return x1 <= x0 || y1 <= y0; }
};

TexelRect unite(const TexelRect& a, const TexelRect& b) {
    if (a.empty()) return b;
    if (b.empty()) return a;
    return {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
}

TexelRect intersect(const TexelRect& a, const TexelRect& b) {
    const TexelRect r{std::max(a.x0, b.x0), std::max(a.y0, b.y0), std::min(a.x1, b.x1), std::min(a.y1, b.y1)};
    return r.empty() ? TexelRect{} : r;
}

// The extent, in camera space (x right, y up), of a convex region's cross-section with the plane
// at depth z; false where the plane misses it.
using Section = std::function<bool(double z, glm::dvec2& lo, glm::dvec2& hi)>;

// Per plane, the texels of light `light`'s grid near the cross-section of a convex region with the
// plane: taken over the depths from plane j-1 to j+1 (the extent is piecewise linear in depth, with
// breaks at `breaks`, which are included) and grown by `margin` texels.
std::vector<TexelRect> texelsNear(const gpu::FrameParams& f, std::uint32_t light, int planes, int margin,
                                  const Section& section, std::span<const double> breaks) {
    const double z0 = f.sweep.x, dz = f.sweep.y, texel = f.lightGrid.z;
    const glm::dvec2 origin(f.lights[light].grid.x, f.lights[light].grid.y), shear(f.lights[light].grid.z, f.lights[light].grid.w);
    const auto gridW = std::int64_t(f.image.z), gridH = std::int64_t(f.image.w);
    std::vector<TexelRect> rects(std::size_t(std::max(planes, 0)));
    for (int j = 0; j < planes; ++j) {
        glm::dvec2 gmin(std::numeric_limits<double>::infinity()), gmax(-std::numeric_limits<double>::infinity());
        auto at = [&](double z) {  // the cross-section at depth z, in grid coordinates
            glm::dvec2 lo, hi;
            if (!section(z, lo, hi)) return;
            const glm::dvec2 offset = origin + (dz > 0.0 ? (z - z0) / dz : 0.0) * shear;
            gmin = glm::min(gmin, (lo - offset) / texel);
            gmax = glm::max(gmax, (hi - offset) / texel);
        };
        const double za = z0 + dz * (j - 1), zb = z0 + dz * (j + 1);
        at(za);
        at(z0 + dz * j);
        at(zb);
        for (double z : breaks)
            if (z > za && z < zb) at(z);
        if (!(gmin.x <= gmax.x)) continue;  // the plane misses the region
        auto clampTo = [](double v, std::int64_t n) { return std::uint32_t(std::clamp<std::int64_t>(std::int64_t(v), 0, n)); };
        TexelRect& r = rects[std::size_t(j)];
        r.x0 = clampTo(std::floor(gmin.x) - margin, gridW);
        r.y0 = clampTo(std::floor(gmin.y) - margin, gridH);
        r.x1 = clampTo(std::ceil(gmax.x) + margin + 1, gridW);
        r.y1 = clampTo(std::ceil(gmax.y) + margin + 1, gridH);
    }
    return rects;
}

CameraCorners frameCorners(const gpu::FrameParams& f, const glm::dvec3& lo, const glm::dvec3& hi) {
    return cameraSpaceCorners(lo, hi, glm::dvec3(f.eye), glm::dvec3(f.right), glm::dvec3(f.up), glm::dvec3(f.forward));
}

// texelsNear for the box lo..hi.
std::vector<TexelRect> texelsNearBox(const gpu::FrameParams& f, std::uint32_t light, int planes, int margin,
                                     const glm::dvec3& lo, const glm::dvec3& hi) {
    const CameraCorners corners = frameCorners(f, lo, hi);
    std::array<double, 8> depths{};
    for (std::size_t i = 0; i < corners.size(); ++i) depths[i] = corners[i].z;
    return texelsNear(f, light, planes, margin,
                      [&](double z, glm::dvec2& a, glm::dvec2& b) { return crossSectionBox(corners, z, a, b); }, depths);
}

// Whether some part of the box lo..hi may be in view: not all of its corners beyond one side of
// the view frustum or behind the eye.
bool boxMayBeInView(const gpu::FrameParams& f, const glm::dvec3& lo, const glm::dvec3& hi) {
    const CameraCorners corners = frameCorners(f, lo, hi);
    const double tx = double(f.eye.w) * double(f.right.w), ty = f.eye.w;
    auto allBeyond = [&](auto distance) {
        return std::all_of(corners.begin(), corners.end(), [&](const glm::dvec3& c) { return distance(c) > 0.0; });
    };
    return !(allBeyond([&](const glm::dvec3& c) { return c.x - c.z * tx; }) ||
             allBeyond([&](const glm::dvec3& c) { return -c.x - c.z * tx; }) ||
             allBeyond([&](const glm::dvec3& c) { return c.y - c.z * ty; }) ||
             allBeyond([&](const glm::dvec3& c) { return -c.y - c.z * ty; }) ||
             allBeyond([&](const glm::dvec3& c) { return -c.z; }));
}

bool isTransparent(const PackedScene& packed, const gpu::GpuObject& o) {
    return packed.materials[o.info.z].absorption.w > 0.0f;
}

// Per plane, the texels of light `light`'s grid that must be swept: those near the bounds'
// cross-section with the plane, grown by `margin` texels for the lookups around points inside
// the bounds. A texel column follows the light and the bounds are convex, so a column is inside
// them over one run of planes: before it the light there has met nothing (it is what light_init
// wrote), after it the light has left the bounds for good.
std::vector<TexelRect> sweptLightTexels(const gpu::FrameParams& f, std::uint32_t light, int planes, int margin) {
    return texelsNearBox(f, light, planes, margin, glm::dvec3(f.boundsMin), glm::dvec3(f.boundsMax));
}

// Per plane, the texels from which a light ray can be refracted on its way from plane j-1 to j: a
// ray only bends (or is reflected) within the index band of a transparent object's box, and until
// then it stays on the texel it started from. The boxes are grown by the band and one step of the
// light (and a texel), so a ray whose step comes near the band counts.
std::vector<TexelRect> refractingLightTexels(const gpu::FrameParams& f, const PackedScene& packed, std::uint32_t light,
                                             int planes) {
    std::vector<TexelRect> rects(std::size_t(std::max(planes, 0)));
    const double cosine = std::max(1e-3, double(glm::dot(glm::vec3(f.lights[light].direction), glm::vec3(f.forward))));
    const double grow = double(f.sweep.w) + double(f.sweep.y) / cosine + double(f.lightGrid.z);
    for (const gpu::GpuObject& o : packed.objects) {
        if (!isTransparent(packed, o)) continue;  // opaque: nothing bends
        const glm::dvec3 lo = glm::dvec3(o.boxMin) - grow, hi = glm::dvec3(o.boxMax) + grow;
        if (!(lo.x <= hi.x && lo.y <= hi.y && lo.z <= hi.z)) continue;
        const std::vector<TexelRect> near = texelsNearBox(f, light, planes, 1, lo, hi);
        for (std::size_t j = 0; j < rects.size(); ++j) rects[j] = unite(rects[j], near[j]);
    }
    return rects;
}

// Per plane, the light texels whose light can still reach a point the view rays look up (the
// forward transport). Light that is not refracted keeps its texel column from plane to plane, so
// before any light can have been refracted a column matters only if it meets the view frustum on
// this plane or a later one, or can still be refracted (by a transparent object, which may send
// it anywhere): the columns outside both carry light that nothing visible receives. From the
// first plane where light may have been refracted every texel can matter (refracted rays move
// across columns), and so can every texel on every plane when view rays may be refracted (a
// transparent object in view sees the scene beyond it in any direction). `refracting` is
// refractingLightTexels of the light.
std::vector<TexelRect> visibleLightTexels(const gpu::FrameParams& f, const PackedScene& packed, std::uint32_t light,
                                          int planes, int margin, const std::vector<TexelRect>& refracting) {
    const TexelRect whole{0, 0, f.image.z, f.image.w};
    std::vector<TexelRect> rects(std::size_t(std::max(planes, 0)), whole);
    const glm::dvec3 grow(f.sweep.w);
    for (const gpu::GpuObject& o : packed.objects)
        if (isTransparent(packed, o) && boxMayBeInView(f, glm::dvec3(o.boxMin) - grow, glm::dvec3(o.boxMax) + grow))
            return rects;
    const double tx = double(f.eye.w) * double(f.right.w), ty = f.eye.w;
    const double nearest = 1e-6 * std::max(1.0, double(f.sweep.y));
    const Section frustum = [&](double z, glm::dvec2& lo, glm::dvec2& hi) {
        if (z <= 0.0) return false;  // behind the eye
        lo = {-z * tx, -z * ty};
        hi = {z * tx, z * ty};
        return true;
    };
    const double breaks[] = {nearest};
    const std::vector<TexelRect> seen = texelsNear(f, light, planes, margin, frustum, breaks);
    std::size_t firstRefracting = rects.size();
    for (std::size_t j = 0; j < rects.size(); ++j)
        if (!refracting[j].empty()) {
            firstRefracting = j;
            break;
        }
    TexelRect later;  // over the planes from j on: the columns that meet the view or may be refracted
    for (std::size_t j = rects.size(); j-- > 0;) {
        later = unite(later, unite(seen[j], refracting[j]));
        if (j < firstRefracting) rects[j] = later;
    }
    return rects;
}

}  // namespace

SweepSize sweepSize(const gpu::FrameParams& frame, const PackedScene& packed) {
    SweepSize s;
    s.width = frame.image.x;
    s.height = frame.image.y;
    s.lightWidth = frame.image.z;
    s.lightHeight = frame.image.w;
    s.lights = frame.counts.y;
    s.planes = std::uint32_t(std::max(1.0f, std::round(frame.sweep.z)));
    s.lightRays = frame.shading.w == float(gpu::LIGHT_SPLAT);
    // Deposits with the forward transport, where the lights make them (makeFrameParams: the
    // scene's `deposits` and a grid fine enough for the bounds).
    bool deposits = false;
    for (std::uint32_t l = 0; l < s.lights; ++l) deposits = deposits || frame.lights[l].direction.w > 0.5f;
    s.receiverSlots = s.lightRays && deposits ? packed.receiverSlots : 0u;
    s.bufferBytes[gpu::BINDING_FRAME] = sizeof(gpu::FrameParams);
    s.bufferBytes[gpu::BINDING_SHAPES] = arrayBytes(packed.shapes);
    s.bufferBytes[gpu::BINDING_PERTURBATIONS] = arrayBytes(packed.perturbations);
    s.bufferBytes[gpu::BINDING_NODES] = arrayBytes(packed.nodes);
    s.bufferBytes[gpu::BINDING_OBJECTS] = arrayBytes(packed.objects);
    s.bufferBytes[gpu::BINDING_MATERIALS] = arrayBytes(packed.materials);
    return s;
}

// The splat targets of the forward light transport and the receivers' deposits:
// LIGHT_FLUX_CHANNELS floats per texel, light and (1 + receiver slots).
static VkDeviceSize lightFluxBytes(const SweepSize& s) {
    return gpu::LIGHT_FLUX_HEADER * sizeof(float) + VkDeviceSize(gpu::LIGHT_FLUX_CHANNELS) * sizeof(float) *
                                                        s.lightWidth * s.lightHeight * std::max<std::uint32_t>(1, s.lights) *
                                                        (1 + s.receiverSlots);
}

// The forward transport's light rays on one plane: one per texel and light (two such buffers, for
// even and odd planes; the backward transport binds token buffers).
static VkDeviceSize lightRayBytes(const SweepSize& s) {
    if (!s.lightRays) return sizeof(gpu::vec4);
    return VkDeviceSize(gpu::LIGHT_RAY_VEC4S) * sizeof(gpu::vec4) * s.lightWidth * s.lightHeight *
           std::max<std::uint32_t>(1, s.lights);
}

MemoryEstimate estimateMemory(const SweepSize& s) {
    MemoryEstimate m;
    const std::uint64_t pixels = std::uint64_t(s.width) * s.height;
    const std::uint64_t lightLayers = 2ull * std::max<std::uint32_t>(1, s.lights);
    m.viewImages = 4 * pixels * kTexel;
    m.lightImages = 2 * std::uint64_t(s.lightWidth) * s.lightHeight * lightLayers * kTexel;
    for (auto b : s.bufferBytes) m.buffers += b;
    m.readback = pixels * kTexel;
    m.buffers += lightFluxBytes(s) + 2 * lightRayBytes(s);
    return m;
}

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
    static const char* bufferSetting[6] = {"scene", "objects", "perturbations", "objects", "objects", "materials"};
    for (int b = 0; b < 6; ++b)
        if (s.bufferBytes[b] > limits.maxStorageBufferRange)
            throw ResourceError(bufferSetting[b],
                                fmt::format("storage buffer {} needs {} bytes, {} allows {} (maxStorageBufferRange); "
                                            "simplify the scene",
                                            b, s.bufferBytes[b], device, limits.maxStorageBufferRange));
    for (const auto& [name, bytes] : {std::pair{"light flux", lightFluxBytes(s)}, std::pair{"light rays", lightRayBytes(s)}})
        if (bytes > limits.maxStorageBufferRange)
            throw ResourceError("light_scale",
                                fmt::format("the {} buffer of a {}x{} light grid for {} light(s) needs {} bytes, {} allows "
                                            "{} (maxStorageBufferRange); lower `light_scale` {}",
                                            name, s.lightWidth, s.lightHeight, s.lights, bytes, device,
                                            limits.maxStorageBufferRange, howTo));

    const std::string bigSide = s.width >= s.height ? "width" : "height";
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

// ---------------------------------------------------------------------------------------------

struct Renderer::Impl {
    vk::Context& context;
    vk::SweepLayout layout;
    vk::PipelineCache pipelines;
    vk::CommandStream stream;
    vk::UniqueQueryPool queries;

    // Kept across renders while the sizes stay the same.
    std::optional<vk::Image> lightIntensity, lightDirection;
    std::optional<vk::Image> viewPosition, viewDirection, viewRadiance, viewThroughput;
    std::array<std::optional<vk::Buffer>, 6> buffers;
    std::optional<vk::Buffer> readback;
    std::optional<vk::Buffer> lightFlux, lightRaysEven, lightRaysOdd;
    std::optional<vk::Buffer> ledgerReadback;  // the light flux buffer's ledger, read after the sweep
    vk::UniqueQueryPool passQueries;  // created on the first render with passTimings

    explicit Impl(vk::Context& c)
        : context(c), layout(c), pipelines(c, layout.pipelineLayout()), stream(c, "sweep commands") {
        if (c.timestampsSupported()) {
            auto info = vk::make<VkQueryPoolCreateInfo>(VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO);
            info.queryType = VK_QUERY_TYPE_TIMESTAMP;
            info.queryCount = 2;
            VkQueryPool pool = VK_NULL_HANDLE;
            VK_CHECK(vkCreateQueryPool(c.device(), &info, nullptr, &pool));
            queries = vk::UniqueQueryPool(c.device(), pool);
            c.name(pool, VK_OBJECT_TYPE_QUERY_POOL, "sweep timestamps");
        }
    }

    void ensureResources(const SweepSize& s) {
        const std::uint32_t layers = 2 * std::max<std::uint32_t>(1, s.lights);
        if (!lightIntensity || lightIntensity->width() != s.lightWidth || lightIntensity->height() != s.lightHeight ||
            lightIntensity->layers() != layers) {
            lightIntensity.reset();
            lightDirection.reset();
            lightIntensity.emplace(context, s.lightWidth, s.lightHeight, layers, true, "light intensity");
            lightDirection.emplace(context, s.lightWidth, s.lightHeight, layers, true, "light direction");
            layout.bind(gpu::BINDING_LIGHT_INTENSITY, *lightIntensity);
            layout.bind(gpu::BINDING_LIGHT_DIRECTION, *lightDirection);
        }
        if (!lightFlux || lightFlux->size() != lightFluxBytes(s)) {
            lightFlux.reset();
            lightFlux.emplace(context, lightFluxBytes(s),
                              VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
                                  VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                              vk::MemoryUse::DeviceLocal, "light flux");
            layout.bind(gpu::BINDING_LIGHT_FLUX, *lightFlux);
        }
        if (!ledgerReadback)
            ledgerReadback.emplace(context, gpu::LIGHT_FLUX_HEADER * sizeof(float), VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                   vk::MemoryUse::Readback, "light ledger readback");
        if (!lightRaysEven || lightRaysEven->size() != lightRayBytes(s)) {
            lightRaysEven.reset();
            lightRaysOdd.reset();
            lightRaysEven.emplace(context, lightRayBytes(s), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::MemoryUse::DeviceLocal,
                                  "light rays, even planes");
            lightRaysOdd.emplace(context, lightRayBytes(s), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, vk::MemoryUse::DeviceLocal,
                                 "light rays, odd planes");
            layout.bind(gpu::BINDING_LIGHT_RAYS, *lightRaysEven);
            layout.bind(gpu::BINDING_LIGHT_RAYS_ODD, *lightRaysOdd);
        }
        if (!viewPosition || viewPosition->width() != s.width || viewPosition->height() != s.height) {
            viewPosition.reset();
            viewDirection.reset();
            viewRadiance.reset();
            viewThroughput.reset();
            readback.reset();
            viewPosition.emplace(context, s.width, s.height, 1, false, "view position");
            viewDirection.emplace(context, s.width, s.height, 1, false, "view direction");
            viewRadiance.emplace(context, s.width, s.height, 1, false, "view radiance");
            viewThroughput.emplace(context, s.width, s.height, 1, false, "view throughput");
            readback.emplace(context, VkDeviceSize(s.width) * s.height * kTexel, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                             vk::MemoryUse::Readback, "radiance readback");
            layout.bind(gpu::BINDING_VIEW_POSITION, *viewPosition);
            layout.bind(gpu::BINDING_VIEW_DIRECTION, *viewDirection);
            layout.bind(gpu::BINDING_VIEW_RADIANCE, *viewRadiance);
            layout.bind(gpu::BINDING_VIEW_THROUGHPUT, *viewThroughput);
        }
        static const char* names[6] = {"frame params", "shapes", "perturbations", "nodes", "objects", "materials"};
        for (int b = 0; b < 6; ++b) {
            if (buffers[b] && buffers[b]->size() >= s.bufferBytes[b]) continue;
            buffers[b].reset();
            // Grow with headroom so that editing a scene rarely reallocates.
            // The headroom stays within maxStorageBufferRange, since the whole buffer is bound.
            const VkDeviceSize limit = context.limits().maxStorageBufferRange;
            const VkDeviceSize size =
                b == 0 ? s.bufferBytes[b] : std::max<VkDeviceSize>(s.bufferBytes[b], std::min(limit, 2 * s.bufferBytes[b]));
            buffers[b].emplace(context, size, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                               vk::MemoryUse::DeviceLocal, names[b]);
            layout.bind(std::uint32_t(b), *buffers[b]);
        }
    }

    void ensurePassQueries() {
        if (passQueries) return;
        auto info = vk::make<VkQueryPoolCreateInfo>(VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO);
        info.queryType = VK_QUERY_TYPE_TIMESTAMP;
        info.queryCount = kPassQueries;
        VkQueryPool pool = VK_NULL_HANDLE;
        VK_CHECK(vkCreateQueryPool(context.device(), &info, nullptr, &pool));
        passQueries = vk::UniqueQueryPool(context.device(), pool);
        context.name(pool, VK_OBJECT_TYPE_QUERY_POOL, "sweep pass timestamps");
    }

    template <class T>
    void uploadArray(std::uint32_t binding, const std::vector<T>& data) {
        if (data.empty()) {
            const std::array<std::uint8_t, kMinBuffer> zeros{};
            vk::upload(stream, *buffers[binding], zeros.data(), zeros.size());
        } else {
            vk::upload(stream, *buffers[binding], data.data(), data.size() * sizeof(T));
        }
    }
};

Renderer::Renderer(vk::Context& context) : context_(&context), impl_(std::make_unique<Impl>(context)) {}
// A render interrupted by an exception (a timeout, say) may leave work in flight: wait for it
// before the images and buffers it uses are destroyed.
Renderer::~Renderer() {
    if (context_ && context_->device()) vkDeviceWaitIdle(context_->device());
}

RenderResult Renderer::render(const Scene& scene, const RenderOptions& options) {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    Impl& r = *impl_;
    vk::Context& ctx = *context_;

    const PackedScene packed = packScene(scene);
    gpu::FrameParams frame = makeFrameParams(scene);
    // Without float atomic adds the splat transport cannot run: the paper's gather takes over.
    if (frame.shading.w == float(gpu::LIGHT_SPLAT) && !ctx.atomicFloatAddSupported())
        frame.shading.w = float(gpu::LIGHT_GATHER);
    SweepSize size = sweepSize(frame, packed);
    // Receivers (the first gpu::MAX_RECEIVER_SLOTS opaque objects) are lit by the flux the light
    // rays deposit on them where the deposits fit; otherwise they look the light up.
    const std::string depositsLeftOut = fitReceiverDeposits(ctx, size);
    frame.counts.z = size.receiverSlots;
    checkResources(ctx, size);  // before anything is allocated

    RenderResult result;
    result.receiverSlots = size.receiverSlots;
    result.depositsLeftOut = depositsLeftOut;
    result.memory = estimateMemory(size);
    result.planes = int(size.planes);

    r.ensureResources(size);
    vk::upload(r.stream, *r.buffers[gpu::BINDING_FRAME], &frame, sizeof frame);
    r.uploadArray(gpu::BINDING_SHAPES, packed.shapes);
    r.uploadArray(gpu::BINDING_PERTURBATIONS, packed.perturbations);
    r.uploadArray(gpu::BINDING_NODES, packed.nodes);
    r.uploadArray(gpu::BINDING_OBJECTS, packed.objects);
    r.uploadArray(gpu::BINDING_MATERIALS, packed.materials);

    // Specialization: the scene's features as constants (unset ones keep the general defaults).
    vk::SpecConstants constants;
    if (options.specialize) constants = specializationConstants(deriveFeatures(scene));
    if (options.skipEmptyPixels) constants.set(gpu::SPEC_SKIP_EMPTY_PIXELS, true);
    result.specialization = constants.key();

    const VkPipeline lightInit = r.pipelines.get(CAUSTICA_SHADER(light_init), constants);
    const bool splat = frame.shading.w == float(gpu::LIGHT_SPLAT);
    const VkPipeline lightStep = splat ? VK_NULL_HANDLE : r.pipelines.get(CAUSTICA_SHADER(light_step), constants);
    const VkPipeline lightSplat = splat ? r.pipelines.get(CAUSTICA_SHADER(light_splat), constants) : VK_NULL_HANDLE;
    const VkPipeline lightResolve = splat ? r.pipelines.get(CAUSTICA_SHADER(light_resolve), constants) : VK_NULL_HANDLE;
    const VkPipeline viewInit = r.pipelines.get(CAUSTICA_SHADER(view_init), constants);
    const VkPipeline viewStep = r.pipelines.get(CAUSTICA_SHADER(view_step), constants);
    const VkPipeline viewFinish = r.pipelines.get(CAUSTICA_SHADER(view_finish), constants);
    const VkPipelineLayout pipelineLayout = r.layout.pipelineLayout();

    const int planes = int(size.planes);
    // Planes 1 .. planes-1 are stepped; with skipping only those near the objects' boxes.
    const auto [firstPlane, lastPlane] =
        options.skipEmptyPlanes ? occupiedPlanes(frame, packed, planes) : std::pair<int, int>{1, planes - 1};
    result.firstPlane = firstPlane;
    result.lastPlane = lastPlane;
    // The light texels each plane sweeps: near the bounds' cross-section, or the whole grid. The
    // margin covers the lookups around points inside the bounds (bilinear, the filter's taps, the
    // back-trace of lightAt).
    std::vector<std::vector<TexelRect>> sweptTexels(size.lights), refractingTexels(size.lights);
    const int lookupMargin = 3 + int(std::ceil(std::max(0.0f, frame.shading.x)));
    const std::vector<TexelRect> wholeGrid(std::size_t(planes), TexelRect{0, 0, size.lightWidth, size.lightHeight});
    for (std::uint32_t l = 0; l < size.lights; ++l) {
        sweptTexels[l] = options.skipLightOutsideBounds ? sweptLightTexels(frame, l, planes, lookupMargin) : wholeGrid;
        if (!splat) continue;
        // The texels whose light a transparent object may bend: the skipping of light outside the
        // bounds and of light nothing visible receives both start from them.
        const std::vector<TexelRect> refracting = options.skipLightOutsideBounds || options.skipInvisibleLight
                                                      ? refractingLightTexels(frame, packed, l, planes)
                                                      : wholeGrid;
        refractingTexels[l] = options.skipLightOutsideBounds ? refracting : wholeGrid;
        // Light that nothing visible receives (the forward transport only: the gather's filter
        // mixes neighbouring columns).
        if (options.skipInvisibleLight) {
            const std::vector<TexelRect> visible = visibleLightTexels(frame, packed, l, planes, lookupMargin, refracting);
            for (int j = 0; j < planes; ++j)
                sweptTexels[l][std::size_t(j)] = intersect(sweptTexels[l][std::size_t(j)], visible[std::size_t(j)]);
        }
    }
    // Per light, the texels (where they started) of the rays that may have been refracted by now:
    // the union of the texels they can be refracted from on the planes so far (grown plane by
    // plane in the loop below). The others are still on their own texels.
    std::vector<TexelRect> refractedRays(size.lights);
    const bool timed = bool(r.queries);
    const bool passTimed = timed && options.passTimings;
    if (passTimed) r.ensurePassQueries();
    double lightNs = 0.0, viewNs = 0.0;
    const std::uint64_t timestampMask =
        ctx.timestampValidBits() >= 64 ? ~0ull : ((1ull << ctx.timestampValidBits()) - 1);
    double gpuNs = 0.0;
    int planesPerSubmission = std::clamp(options.firstSubmissionPlanes, 1, kMaxPlanesPerSubmission);
    int next = firstPlane;  // the next plane to record
    bool initialised = false;

    while (true) {
        const int first = next;
        // The initialisation counts as one of the first submission's planes (it was plane 0).
        const int budget = initialised ? planesPerSubmission : planesPerSubmission - 1;
        const int last = std::max(first, std::min(lastPlane + 1, first + budget));  // exclusive
        vk::Recorder rec(r.stream.begin());
        if (timed) {
            vkCmdResetQueryPool(rec.commands(), r.queries.get(), 0, 2);
            vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT, r.queries.get(), 0);
        }
        // Per-pass timestamps: marks[i] is the pass (0 light, 1 view) that ran between
        // timestamps i and i + 1.
        std::vector<int> marks;
        if (passTimed) {
            vkCmdResetQueryPool(rec.commands(), r.passQueries.get(), 0, kPassQueries);
            vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, r.passQueries.get(), 0);
        }
        auto mark = [&](int pass) {
            if (!passTimed) return;
            marks.push_back(pass);
            vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, r.passQueries.get(),
                                 std::uint32_t(marks.size()));
        };
        rec.bindDescriptorSet(pipelineLayout, r.layout.set());
        // A light pass over `texels` of plane `plane`, whose swept texels are `swept` (and whose
        // unrefracted light comes from `sources` of the plane before).
        auto dispatchLight = [&](VkPipeline pipeline, std::uint32_t plane, std::uint32_t light, const TexelRect& texels,
                                 const TexelRect& swept, const TexelRect& sources) {
            if (texels.empty()) return;
            rec.bindPipeline(pipeline);
            auto corners = [](const TexelRect& t) { return gpu::uvec4(t.x0, t.y0, t.x1, t.y1); };
            const gpu::SweepPush push{plane, light, 0, 0, corners(texels), corners(swept), corners(sources)};
            rec.push(pipelineLayout, &push, sizeof push);
            rec.dispatchCovering(texels.x1 - texels.x0, texels.y1 - texels.y0, gpu::WORKGROUP_X, gpu::WORKGROUP_Y);
        };
        // A pass over all of a w x h grid (the view passes, and light_init over the light grid).
        auto dispatch = [&](VkPipeline pipeline, std::uint32_t plane, std::uint32_t light, std::uint32_t w,
                            std::uint32_t h) {
            const TexelRect all{0, 0, w, h};
            dispatchLight(pipeline, plane, light, all, all, all);
        };

        int plane = first;
        if (!initialised) {
            const std::array<VkImage, 6> images{r.lightIntensity->get(), r.lightDirection->get(),
                                                r.viewPosition->get(),   r.viewDirection->get(),
                                                r.viewRadiance->get(),   r.viewThroughput->get()};
            rec.imagesToGeneral(images);
            // The splat targets start empty; light_resolve empties them again after each plane.
            if (splat) rec.zeroForCompute(r.lightFlux->get());
            // The light starts on the plane before the first one stepped: in front of it nothing
            // has met the light yet. The view rays start on plane 0.
            for (std::uint32_t l = 0; l < size.lights; ++l)
                dispatch(lightInit, std::uint32_t(firstPlane - 1), l, size.lightWidth, size.lightHeight);
            mark(0);
            dispatch(viewInit, 0, 0, size.width, size.height);
            rec.computeToCompute();
            mark(1);
            initialised = true;
        }
        for (; plane < last; ++plane) {
            auto swept = [&](std::uint32_t l, int j) -> const TexelRect& { return sweptTexels[l][std::size_t(j)]; };
            if (splat) {
                for (std::uint32_t l = 0; l < size.lights; ++l) {
                    // Sources: the texels of plane j-1 whose unrefracted light can land on plane
                    // j's swept ones. The rays run by the texel they started from: those there,
                    // and those that may have been refracted before.
                    const TexelRect sources = unite(swept(l, plane - 1), swept(l, plane));
                    refractedRays[l] = unite(refractedRays[l], refractingTexels[l][std::size_t(plane)]);
                    dispatchLight(lightSplat, std::uint32_t(plane), l, unite(sources, refractedRays[l]), swept(l, plane),
                                  sources);
                }
                rec.computeToCompute();  // flux splatted onto plane j -> its resolve
                for (std::uint32_t l = 0; l < size.lights; ++l)
                    dispatchLight(lightResolve, std::uint32_t(plane), l, swept(l, plane), swept(l, plane), swept(l, plane));
            } else {
                for (std::uint32_t l = 0; l < size.lights; ++l)
                    dispatchLight(lightStep, std::uint32_t(plane), l, swept(l, plane), swept(l, plane), swept(l, plane));
            }
            for (std::uint32_t l = 0; l < size.lights; ++l) result.lightTexelsSwept += swept(l, plane).area();
            result.lightTexelsInGrid += std::uint64_t(size.lights) * size.lightWidth * size.lightHeight;
            rec.computeToCompute();  // light of plane j -> view pass of plane j
            mark(0);
            dispatch(viewStep, std::uint32_t(plane), 0, size.width, size.height);
            rec.computeToCompute();  // view and light of plane j -> plane j + 1
            mark(1);
        }
        const bool finished = last > lastPlane;
        if (finished) {
            dispatch(viewFinish, std::uint32_t(planes - 1), 0, size.width, size.height);
            mark(1);
        }
        if (timed) vkCmdWriteTimestamp2(rec.commands(), VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT, r.queries.get(), 1);
        if (finished) {
            // The next render discards it again (imagesToGeneral from UNDEFINED).
            rec.computeToCopySource(r.viewRadiance->get());
            VkBufferImageCopy region{};
            region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
            region.imageExtent = {size.width, size.height, 1};
            vkCmdCopyImageToBuffer(rec.commands(), r.viewRadiance->get(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                                   r.readback->get(), 1, &region);
            if (splat) {
                rec.computeToTransfer();
                const VkBufferCopy ledger{0, 0, gpu::LIGHT_FLUX_HEADER * sizeof(float)};
                vkCmdCopyBuffer(rec.commands(), r.lightFlux->get(), r.ledgerReadback->get(), 1, &ledger);
            }
            rec.transferToHost();
        }

        const auto submitted = Clock::now();
        r.stream.submit();
        const double wallChunkMs = std::chrono::duration<double, std::milli>(Clock::now() - submitted).count();
        result.dispatches += rec.dispatches();
        result.barriers += rec.barriers();
        result.submissions++;

        double chunkMs = wallChunkMs;
        if (timed) {
            std::array<std::uint64_t, 2> ticks{};
            VK_CHECK(vkGetQueryPoolResults(ctx.device(), r.queries.get(), 0, 2, sizeof ticks, ticks.data(),
                                           sizeof(std::uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
            const std::uint64_t delta = ((ticks[1] & timestampMask) - (ticks[0] & timestampMask)) & timestampMask;
            const double ns = double(delta) * ctx.timestampPeriodNs();
            gpuNs += ns;
            chunkMs = ns * 1e-6;
        }
        if (passTimed && !marks.empty()) {
            std::vector<std::uint64_t> ticks(marks.size() + 1);
            VK_CHECK(vkGetQueryPoolResults(ctx.device(), r.passQueries.get(), 0, std::uint32_t(ticks.size()),
                                           ticks.size() * sizeof(std::uint64_t), ticks.data(), sizeof(std::uint64_t),
                                           VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
            for (std::size_t i = 0; i < marks.size(); ++i) {
                const std::uint64_t delta = ((ticks[i + 1] & timestampMask) - (ticks[i] & timestampMask)) & timestampMask;
                (marks[i] == 0 ? lightNs : viewNs) += double(delta) * ctx.timestampPeriodNs();
            }
        }
        next = last;
        if (options.progress) options.progress(finished ? planes : next, planes);
        if (finished) break;

        // Planes per submission from the measured cost per plane, so that one submission stays
        // near the target (well below the watchdogs' seconds).
        const int done = std::max(1, last - first);
        const double perPlaneMs = std::max(1e-3, chunkMs / double(done));
        planesPerSubmission = std::clamp(int(options.submissionTargetMs / perPlaneMs), 1, kMaxPlanesPerSubmission);
    }

    result.gpuMs = timed ? gpuNs * 1e-6 : -1.0;
    if (passTimed) {
        result.lightMs = lightNs * 1e-6;
        result.viewMs = viewNs * 1e-6;
    }
    result.image = ImageRGBA(int(size.width), int(size.height));
    r.readback->read(result.image.pixels.data(), result.image.pixels.size() * sizeof(float));
    if (splat) {
        std::array<float, gpu::LIGHT_FLUX_HEADER> ledger{};
        r.ledgerReadback->read(ledger.data(), sizeof ledger);
        const double texelArea = double(frame.lightGrid.z) * double(frame.lightGrid.w);
        const glm::dvec3 extent = glm::dvec3(frame.boundsMax) - glm::dvec3(frame.boundsMin);
        for (std::uint32_t l = 0; l < size.lights; ++l) {
            const glm::dvec3 d = glm::abs(glm::dvec3(frame.lights[l].direction)), e(frame.lights[l].irradiance);
            const double area = d.x * extent.y * extent.z + d.y * extent.x * extent.z + d.z * extent.x * extent.y;
            result.lightLedger.push_back({ledger[l * gpu::LIGHT_LEDGER_FLOATS + gpu::LIGHT_LEDGER_REFLECTED] * texelArea,
                                          ledger[l * gpu::LIGHT_LEDGER_FLOATS + gpu::LIGHT_LEDGER_TURNED_BACK] * texelArea,
                                          (e.x + e.y + e.z) / 3.0 * area});
        }
    }
    result.wallMs = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    return result;
}

}  // namespace caustica
