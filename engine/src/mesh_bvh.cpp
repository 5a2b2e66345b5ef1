// The meshes' bounding volume hierarchy: Embree's builder (binned SAH, binary nodes) makes the
// tree in its own memory through the callbacks below; one pass then writes it depth first as
// GpuBvhNode, with the boxes taken again from the triangles' vertices and widened by a margin.
#include <caustica/mesh_bvh.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <new>
#include <stdexcept>
#include <string>

#include <embree3/rtcore.h>
#include <embree3/rtcore_builder.h>
#include <fmt/format.h>

namespace caustica {

namespace {

// A node as the builder's callbacks make it, in the memory of Embree's BVH object: a leaf holds
// `count` input triangles, an inner node (count 0) two children.
struct BuildNode {
    std::uint32_t count = 0;
    const std::uint32_t* triangles = nullptr;
    const BuildNode* children[2] = {nullptr, nullptr};
};

const char* errorName(RTCError code) {
    switch (code) {
        case RTC_ERROR_NONE: return "RTC_ERROR_NONE";
        case RTC_ERROR_UNKNOWN: return "RTC_ERROR_UNKNOWN";
        case RTC_ERROR_INVALID_ARGUMENT: return "RTC_ERROR_INVALID_ARGUMENT";
        case RTC_ERROR_INVALID_OPERATION: return "RTC_ERROR_INVALID_OPERATION";
        case RTC_ERROR_OUT_OF_MEMORY: return "RTC_ERROR_OUT_OF_MEMORY";
        case RTC_ERROR_UNSUPPORTED_CPU: return "RTC_ERROR_UNSUPPORTED_CPU";
        case RTC_ERROR_CANCELLED: return "RTC_ERROR_CANCELLED";
    }
    return "an unknown Embree error";
}

[[noreturn]] void throwEmbreeError(RTCError code, const std::string& message) {
    throw std::runtime_error(fmt::format("Embree could not build the meshes' bounding volume hierarchy: {}{}{}",
                                         errorName(code), message.empty() ? "" : ": ", message));
}

// What the callbacks share. Embree calls them from its worker threads.
struct BuildState {
    std::mutex mutex;
    RTCError error = RTC_ERROR_NONE;  // the first error Embree reported, and its message
    std::string message;
    const BvhProgress* progress = nullptr;
    bool cancelled = false;
    bool incomplete = false;  // a node could not be made (rtcThreadLocalAlloc gave nothing) or linked
};

void onError(void* user, RTCError code, const char* message) {
    auto& state = *static_cast<BuildState*>(user);
    const std::lock_guard lock(state.mutex);
    if (state.error != RTC_ERROR_NONE) return;
    state.error = code;
    state.message = message ? message : "";
}

bool onProgress(void* user, double done) {
    auto& state = *static_cast<BuildState*>(user);
    const std::lock_guard lock(state.mutex);
    if (!state.cancelled && !(*state.progress)(std::clamp(done, 0.0, 1.0))) state.cancelled = true;
    return !state.cancelled;
}

void noteIncomplete(void* user) {
    auto& state = *static_cast<BuildState*>(user);
    const std::lock_guard lock(state.mutex);
    state.incomplete = true;
}

void* createNode(RTCThreadLocalAllocator allocator, unsigned int /*childCount*/, void* user) {
    void* memory = rtcThreadLocalAlloc(allocator, sizeof(BuildNode), alignof(BuildNode));
    if (!memory) {
        noteIncomplete(user);
        return nullptr;
    }
    return new (memory) BuildNode{};
}

void setNodeChildren(void* node, void** children, unsigned int childCount, void* user) {
    if (!node) return;
    auto* n = static_cast<BuildNode*>(node);
    if (childCount < 1 || childCount > 2) {  // a binary build never makes another count
        noteIncomplete(user);
        return;
    }
    for (unsigned int i = 0; i < childCount; ++i) n->children[i] = static_cast<const BuildNode*>(children[i]);
}

// The boxes are taken from the triangles in the flattening pass, which also widens them.
void setNodeBounds(void* /*node*/, const RTCBounds** /*bounds*/, unsigned int /*childCount*/, void* /*user*/) {}

void* createLeaf(RTCThreadLocalAllocator allocator, const RTCBuildPrimitive* primitives, size_t count, void* user) {
    void* memory = rtcThreadLocalAlloc(allocator, sizeof(BuildNode), alignof(BuildNode));
    void* ids = rtcThreadLocalAlloc(allocator, count * sizeof(std::uint32_t), alignof(std::uint32_t));
    if (!memory || !ids) {
        noteIncomplete(user);
        return nullptr;
    }
    auto* triangles = static_cast<std::uint32_t*>(ids);
    for (size_t i = 0; i < count; ++i) triangles[i] = primitives[i].primID;
    return new (memory) BuildNode{.count = std::uint32_t(count), .triangles = triangles};
}

struct Box {
    glm::vec3 lo{std::numeric_limits<float>::infinity()};
    glm::vec3 hi{-std::numeric_limits<float>::infinity()};
    void extend(const glm::vec3& p) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    void extend(const Box& b) {
        lo = glm::min(lo, b.lo);
        hi = glm::max(hi, b.hi);
    }
};

// A leaf's box widened by 4 ulps of its largest coordinate, so that its triangles lie strictly
// inside it (a triangle in an axis plane, a box of no thickness) and a traversal's rounding in the
// slab test and the triangle test does not lose a hit at its faces.
Box widened(Box b) {
    const glm::vec3 extent = glm::max(glm::abs(b.lo), glm::abs(b.hi));
    const float largest = std::max({extent.x, extent.y, extent.z});
    const float margin = std::max(largest * 0x1p-21f, std::numeric_limits<float>::min());
    const float most = std::numeric_limits<float>::max();
    b.lo = glm::max(b.lo - margin, glm::vec3(-most));
    b.hi = glm::min(b.hi + margin, glm::vec3(most));
    return b;
}

class Flattener {
public:
    Flattener(std::span<const std::array<glm::vec3, 3>> triangles, MeshBvh& out) : triangles_(triangles), out_(out) {}

    // Writes the subtree of `node` from out_.nodes.size() on; returns its box.
    Box flatten(const BuildNode* node, std::uint32_t depth) {
        if (!node) throw std::runtime_error("Embree's builder left a node of the meshes' hierarchy unmade");
        if (node->count == 0 && !node->children[1]) return flatten(node->children[0], depth);  // one child
        out_.depth = std::max(out_.depth, depth);
        const std::size_t index = out_.nodes.size();
        out_.nodes.emplace_back();
        Box box;
        if (node->count > 0) {
            if (node->count > kMaxBvhLeafTriangles)
                throw std::runtime_error(fmt::format("Embree's builder made a leaf of {} triangles (at most {})",
                                                     node->count, kMaxBvhLeafTriangles));
            const auto first = std::uint32_t(out_.triangleOrder.size());
            for (std::uint32_t i = 0; i < node->count; ++i) {
                const std::uint32_t t = node->triangles[i];
                out_.triangleOrder.push_back(t);
                for (const glm::vec3& p : triangles_[t]) box.extend(p);
            }
            box = widened(box);
            out_.nodes[index] = {.boxMin = box.lo, .first = first, .boxMax = box.hi, .count = node->count};
        } else {
            box.extend(flatten(node->children[0], depth + 1));
            const auto second = std::uint32_t(out_.nodes.size());
            box.extend(flatten(node->children[1], depth + 1));
            out_.nodes[index] = {.boxMin = box.lo, .first = second, .boxMax = box.hi, .count = 0};
        }
        return box;
    }

private:
    std::span<const std::array<glm::vec3, 3>> triangles_;
    MeshBvh& out_;
};

struct DeviceDeleter {
    void operator()(RTCDevice device) const { rtcReleaseDevice(device); }
};
struct BvhDeleter {
    void operator()(RTCBVH bvh) const { rtcReleaseBVH(bvh); }
};

}  // namespace

MeshBvh buildMeshBvh(std::span<const std::array<glm::vec3, 3>> triangles, const BvhProgress& progress) {
    const auto start = std::chrono::steady_clock::now();
    MeshBvh bvh;
    if (triangles.size() >= std::numeric_limits<std::uint32_t>::max())
        throw std::runtime_error(fmt::format("{} mesh triangles are more than the hierarchy can index ({})",
                                             triangles.size(), std::numeric_limits<std::uint32_t>::max() - 1));
    std::vector<RTCBuildPrimitive> primitives(triangles.size());
    for (std::size_t i = 0; i < triangles.size(); ++i) {
        Box box;
        for (const glm::vec3& p : triangles[i]) {
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
                throw std::runtime_error(
                    fmt::format("mesh triangle {} has a vertex that is not finite: ({}, {}, {})", i, p.x, p.y, p.z));
            box.extend(p);
        }
        primitives[i] = {.lower_x = box.lo.x, .lower_y = box.lo.y, .lower_z = box.lo.z, .geomID = 0,
                         .upper_x = box.hi.x, .upper_y = box.hi.y, .upper_z = box.hi.z, .primID = std::uint32_t(i)};
    }
    if (!triangles.empty()) {
        BuildState state;  // outlives the device, which reports to it
        const std::unique_ptr<RTCDeviceTy, DeviceDeleter> device(rtcNewDevice(nullptr));
        if (!device) throwEmbreeError(rtcGetDeviceError(nullptr), "no device");
        state.progress = progress ? &progress : nullptr;
        rtcSetDeviceErrorFunction(device.get(), onError, &state);
        const std::unique_ptr<RTCBVHTy, BvhDeleter> embreeBvh(rtcNewBVH(device.get()));

        RTCBuildArguments args = rtcDefaultBuildArguments();
        // MEDIUM: binned SAH over the triangles' boxes. HIGH adds spatial splits, which put a
        // triangle in more than one leaf (docs/method.md, "Meshes: the hierarchy").
        args.buildQuality = RTC_BUILD_QUALITY_MEDIUM;
        args.maxBranchingFactor = 2;
        args.maxDepth = kMaxBvhDepth;
        args.minLeafSize = 1;
        args.maxLeafSize = kMaxBvhLeafTriangles;
        args.traversalCost = 1.0f;
        args.intersectionCost = 1.0f;
        args.bvh = embreeBvh.get();
        args.primitives = primitives.data();
        args.primitiveCount = primitives.size();
        args.primitiveArrayCapacity = primitives.size();
        args.createNode = createNode;
        args.setNodeChildren = setNodeChildren;
        args.setNodeBounds = setNodeBounds;
        args.createLeaf = createLeaf;
        args.buildProgress = state.progress ? onProgress : nullptr;
        args.userPtr = &state;

        const auto* root = static_cast<const BuildNode*>(rtcBuildBVH(&args));
        RTCError error = state.error;
        if (error == RTC_ERROR_NONE) error = rtcGetDeviceError(device.get());
        if (error == RTC_ERROR_NONE && state.cancelled) error = RTC_ERROR_CANCELLED;
        if (error != RTC_ERROR_NONE) throwEmbreeError(error, state.message);
        if (!root || state.incomplete) throwEmbreeError(RTC_ERROR_UNKNOWN, "the builder returned no tree");

        bvh.nodes.reserve(2 * triangles.size() - 1);
        bvh.triangleOrder.reserve(triangles.size());
        Flattener(triangles, bvh).flatten(root, 1);
        if (bvh.triangleOrder.size() != triangles.size())
            throw std::runtime_error(fmt::format("Embree's builder placed {} of {} mesh triangles",
                                                 bvh.triangleOrder.size(), triangles.size()));
    }
    bvh.buildSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return bvh;
}

}  // namespace caustica
