// The bounding volume hierarchy over the scene's mesh triangles that the shaders traverse
// (gpu::GpuBvhNode), built on the host with Embree's BVH builder (rtcBuildBVH).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include <caustica_shared.h>

namespace caustica {

// Most triangles in one leaf.
inline constexpr std::uint32_t kMaxBvhLeafTriangles = 4;

struct MeshBvh {
    // Depth first from the root (node 0): an inner node's first child follows it, its second is
    // at `first`; a leaf holds packed triangles [first, first + count). Empty for no triangles.
    std::vector<gpu::GpuBvhNode> nodes;
    // Packed triangle i is input triangle triangleOrder[i] (every input triangle once).
    std::vector<std::uint32_t> triangleOrder;
    double buildSeconds = 0.0;  // wall time of the build
};

// Builds the hierarchy over the triangles (world space). Degenerate triangles are kept (they are
// never hit). Throws std::runtime_error where Embree fails (its error named).
MeshBvh buildMeshBvh(std::span<const std::array<glm::vec3, 3>> triangles);

}  // namespace caustica
