// What a sweep runs, decided before anything is recorded, without Vulkan: the planes it steps,
// and per light and plane the light texels each light pass runs over. The renderer records its
// passes from a SweepPlan; tests check a plan on its own.
#pragma once

#include <cstdint>
#include <vector>

#include <caustica/pack.hpp>
#include <caustica_shared.h>

namespace caustica {

// Texels x0 <= x < x1, y0 <= y < y1 of a light grid.
struct TexelRect {
    std::uint32_t x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    std::uint64_t area() const { return std::uint64_t(x1 - x0) * std::uint64_t(y1 - y0); }
    bool empty() const { return x1 <= x0 || y1 <= y0; }
    bool contains(std::uint32_t x, std::uint32_t y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
    gpu::uvec4 corners() const { return {x0, y0, x1, y1}; }
};

TexelRect unite(const TexelRect& a, const TexelRect& b);
TexelRect intersect(const TexelRect& a, const TexelRect& b);

// Which work a plan may leave out (RenderOptions has the same switches; each gives the same image).
struct SweepSkips {
    bool emptyPlanes = true;          // the planes in front of and behind every object's box
    bool lightOutsideBounds = true;   // light texels away from the bounds' cross-section
    bool invisibleLight = true;       // light texels nothing visible receives (forward transport)
    bool straightLight = true;        // light rays no transparent object can refract, stepped in one pass
};

// Per plane j (indexed 0 .. planes-1) of one light.
struct LightPlan {
    std::vector<TexelRect> swept;     // the texels near the bounds' cross-section (and in view)
    std::vector<TexelRect> stepped;   // the rays light_splat.comp runs, by the texel they started on
    std::vector<TexelRect> sources;   // the texels of plane j-1 whose unrefracted light lands on swept ones
    std::vector<TexelRect> resolved;  // the texels whose light light_resolve.comp turns into the light images
};

struct SweepPlan {
    int planes = 0;
    int firstPlane = 1, lastPlane = 0;  // the planes stepped, inclusive
    // The forward transport's straight light (SweepSkips::straightLight, where every receiver is
    // lit by deposits): light_straight.comp carries every ray up to the first plane whose
    // `stepped` texels hold its texel (they only grow from plane to plane).
    bool straightLight = false;
    std::vector<LightPlan> lights;
};

// `splat`: the forward transport (light rays); `deposits`: every light deposits on every receiver,
// so that the light images are read only near transparent objects (by their highlights).
SweepPlan planSweep(const gpu::FrameParams& frame, const PackedScene& packed, const SweepSkips& skips, bool splat,
                    bool deposits);

}  // namespace caustica
