// The bounding volume hierarchy over the scene's mesh triangles that the shaders traverse
// (gpu::GpuBvhNode), built on the host with Embree's BVH builder (rtcBuildBVH).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <caustica_shared.h>

namespace caustica {

// Most triangles in one leaf.
inline constexpr std::uint32_t kMaxBvhLeafTriangles = 4;
// Most nodes on the way from the root to a leaf, both counted: a traversal that keeps the farther
// child on a stack and descends into the nearer one needs kMaxBvhDepth - 1 entries.
inline constexpr std::uint32_t kMaxBvhDepth = 48;

struct MeshBvh {
    // Depth first from the root (node 0): an inner node's first child follows it, its second is
    // at `first`; a leaf holds packed triangles [first, first + count). Empty for no triangles.
    // A leaf's box holds its triangles with a margin of a few ulps (of the box's largest
    // coordinate), an inner node's is the union of its children's.
    std::vector<gpu::GpuBvhNode> nodes;
    // Packed triangle i is input triangle triangleOrder[i] (every input triangle once).
    std::vector<std::uint32_t> triangleOrder;
    double buildSeconds = 0.0;  // wall time of the build
    std::uint32_t depth = 0;    // nodes on the longest way from the root to a leaf (0 when empty)
};

// Called now and then during a build, from any of Embree's threads but never two at once, with
// the share of the triangles placed (0 to 1); returning false cancels the build.
using BvhProgress = std::function<bool(double done)>;

// Builds the hierarchy over the triangles (world space). Degenerate triangles are kept (they are
// never hit). Throws std::runtime_error where a vertex is not finite, and where Embree fails or
// the build is cancelled (Embree's error named).
MeshBvh buildMeshBvh(std::span<const std::array<glm::vec3, 3>> triangles, const BvhProgress& progress = {});

}  // namespace caustica
