// The sweep's plan: the planes stepped and the light texels each pass runs over (docs/method.md,
// "The passes of one plane").
#include <caustica/sweep/plan.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <span>
#include <utility>

namespace caustica {

TexelRect unite(const TexelRect& a, const TexelRect& b) {
    if (a.empty()) return b;
    if (b.empty()) return a;
    return {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
}

TexelRect intersect(const TexelRect& a, const TexelRect& b) {
    const TexelRect r{std::max(a.x0, b.x0), std::max(a.y0, b.y0), std::min(a.x1, b.x1), std::min(a.y1, b.y1)};
    return r.empty() ? TexelRect{} : r;
}

namespace {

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
    const double z0 = frame.firstPlaneDepth, dz = frame.planeSpacing;
    if (!(dz > 0.0)) return {1, planes - 1};
    const double front = std::floor((zmin - z0) / dz) - 1.0, back = std::ceil((zmax - z0) / dz) + 1.0;
    const int first = int(std::clamp(front, 1.0, double(planes)));
    const int last = int(std::clamp(back, 0.0, double(planes - 1)));
    return {first, last};
}

// The extent, in camera space (x right, y up), of a convex region's cross-section with the plane
// at depth z; false where the plane misses it.
using Section = std::function<bool(double z, glm::dvec2& lo, glm::dvec2& hi)>;

// Per plane, the texels of light `light`'s grid near the cross-section of a convex region with the
// plane: taken over the depths from plane j-1 to j+1 (the extent is piecewise linear in depth, with
// breaks at `breaks`, which are included) and grown by `margin` texels.
std::vector<TexelRect> texelsNear(const gpu::FrameParams& f, std::uint32_t light, int planes, int margin,
                                  const Section& section, std::span<const double> breaks) {
    const double z0 = f.firstPlaneDepth, dz = f.planeSpacing, texel = f.lightTexel.x;
    const glm::dvec2 origin(f.lights[light].gridOrigin), shear(f.lights[light].gridShear);
    const auto gridW = std::int64_t(f.lightWidth), gridH = std::int64_t(f.lightHeight);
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
    const double tx = double(f.tanHalfFov) * double(f.aspect), ty = f.tanHalfFov;
    auto allBeyond = [&](auto distance) {
        return std::all_of(corners.begin(), corners.end(), [&](const glm::dvec3& c) { return distance(c) > 0.0; });
    };
    return !(allBeyond([&](const glm::dvec3& c) { return c.x - c.z * tx; }) ||
             allBeyond([&](const glm::dvec3& c) { return -c.x - c.z * tx; }) ||
             allBeyond([&](const glm::dvec3& c) { return c.y - c.z * ty; }) ||
             allBeyond([&](const glm::dvec3& c) { return -c.y - c.z * ty; }) ||
             allBeyond([&](const glm::dvec3& c) { return -c.z; }));
}

// Transparent media and metal mirrors turn light (and view rays): near them light is stepped.
bool isTransparent(const PackedScene& packed, const gpu::GpuObject& o) {
    const gpu::GpuMaterial& m = packed.materials[o.material];
    return m.ior > 0.0f || m.metal != glm::vec3(0.0f);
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
    const double grow = double(f.indexSmoothing) + double(f.planeSpacing) / cosine + double(f.lightTexel.x);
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
    const TexelRect whole{0, 0, f.lightWidth, f.lightHeight};
    std::vector<TexelRect> rects(std::size_t(std::max(planes, 0)), whole);
    const glm::dvec3 grow(f.indexSmoothing);
    for (const gpu::GpuObject& o : packed.objects)
        if (isTransparent(packed, o) && boxMayBeInView(f, glm::dvec3(o.boxMin) - grow, glm::dvec3(o.boxMax) + grow))
            return rects;
    const double tx = double(f.tanHalfFov) * double(f.aspect), ty = f.tanHalfFov;
    const double nearest = 1e-6 * std::max(1.0, double(f.planeSpacing));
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

// r grown by `margin` texels on every side, within the grid.
TexelRect grow(const TexelRect& r, int margin, const gpu::FrameParams& f) {
    if (r.empty()) return r;
    auto clampTo = [](std::int64_t v, std::int64_t n) { return std::uint32_t(std::clamp<std::int64_t>(v, 0, n)); };
    return {clampTo(std::int64_t(r.x0) - margin, f.lightWidth), clampTo(std::int64_t(r.y0) - margin, f.lightHeight),
            clampTo(std::int64_t(r.x1) + margin, f.lightWidth), clampTo(std::int64_t(r.y1) + margin, f.lightHeight)};
}

}  // namespace

SweepPlan planSweep(const gpu::FrameParams& frame, const PackedScene& packed, const SweepSkips& skips, bool splat,
                    bool deposits) {
    SweepPlan plan;
    plan.planes = std::max(1, int(std::lround(frame.planeCount)));
    const int planes = plan.planes;
    const std::size_t n = std::size_t(planes);
    std::tie(plan.firstPlane, plan.lastPlane) =
        skips.emptyPlanes ? occupiedPlanes(frame, packed, planes) : std::pair<int, int>{1, planes - 1};
    plan.straightLight = splat && deposits && skips.straightLight;
    const std::uint32_t lights = frame.lightCount;
    // The margin covers the lookups around points inside the bounds (bilinear, the filter's taps,
    // the back-trace of lightAt).
    const int lookupMargin = 3 + int(std::ceil(std::max(0.0f, frame.filterWidth)));
    const std::vector<TexelRect> wholeGrid(n, TexelRect{0, 0, frame.lightWidth, frame.lightHeight});
    plan.lights.resize(lights);
    for (std::uint32_t l = 0; l < lights; ++l) {
        LightPlan& lp = plan.lights[l];
        lp.swept = skips.lightOutsideBounds ? sweptLightTexels(frame, l, planes, lookupMargin) : wholeGrid;
        lp.sources.assign(n, TexelRect{});
        for (std::size_t j = 1; j < n; ++j) lp.sources[j] = unite(lp.swept[j - 1], lp.swept[j]);
        if (!splat) {  // the gather: every swept texel, every plane
            lp.stepped = lp.swept;
            lp.resolved = lp.swept;
            continue;
        }
        // The texels whose light a transparent object may bend: the skipping of light outside the
        // bounds, of light nothing visible receives and of straight light all start from them.
        const bool needRefracting = skips.lightOutsideBounds || skips.invisibleLight || plan.straightLight;
        const std::vector<TexelRect> refracting = needRefracting ? refractingLightTexels(frame, packed, l, planes) : wholeGrid;
        // Light that nothing visible receives (the forward transport only: the gather's filter
        // mixes neighbouring columns).
        if (skips.invisibleLight) {
            const std::vector<TexelRect> visible = visibleLightTexels(frame, packed, l, planes, lookupMargin, refracting);
            for (std::size_t j = 0; j < n; ++j) lp.swept[j] = intersect(lp.swept[j], visible[j]);
            for (std::size_t j = 1; j < n; ++j) lp.sources[j] = unite(lp.swept[j - 1], lp.swept[j]);
        }
        lp.stepped.assign(n, TexelRect{});
        lp.resolved.assign(n, TexelRect{});
        TexelRect so_far;  // the union over the planes up to j
        for (std::size_t j = 0; j < n; ++j) {
            if (plan.straightLight) {
                // Only the light near transparent objects is stepped and resolved: the highlights
                // look it up there; the rays elsewhere go straight (light_straight.comp).
                const TexelRect nearGlass =
                    grow(unite(refracting[j], j + 1 < n ? refracting[j + 1] : TexelRect{}), lookupMargin, frame);
                so_far = unite(so_far, nearGlass);
                lp.stepped[j] = so_far;
                lp.resolved[j] = intersect(nearGlass, lp.swept[j]);
            } else {
                // The rays on the sources' texels, and those that may have been refracted by now
                // (which started near a transparent object's box on some plane so far).
                so_far = unite(so_far, skips.lightOutsideBounds ? refracting[j] : wholeGrid[j]);
                lp.stepped[j] = unite(lp.sources[j], so_far);
                lp.resolved[j] = lp.swept[j];
            }
        }
    }
    return plan;
}

}  // namespace caustica
