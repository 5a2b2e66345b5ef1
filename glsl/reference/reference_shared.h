// Structs and binding numbers of the reference renderer (caustica reference), shared by
// engine/src/reference/renderer.cpp and glsl/reference/reference_*.comp. The scene buffers keep
// bindings 0-5 of caustica_shared.h; the reference adds its own buffers at 12-16 (its descriptor
// set layout is its own, engine/include/caustica/bindings.hpp: kReferenceBindings, so the sweep's
// images 6-11 are not part of it).
#ifndef CAUSTICA_REFERENCE_SHARED_H
#define CAUSTICA_REFERENCE_SHARED_H

#include "caustica_shared.h"

#ifdef __cplusplus
namespace caustica::gpu {
#endif

CAUSTICA_CONST BINDING_REF_PARAMS = 12;  // ReferenceParams
CAUSTICA_CONST BINDING_REF_CAMERA = 13;  // vec4 x 2 per pixel: (rgb sum of camera-path radiance, samples), (samples seen through glass, 0, 0, 0)
CAUSTICA_CONST BINDING_REF_SPLAT = 14;   // uvec4 x 2 per pixel: 64-bit fixed-point sums (lo.rgb, hi.rgb)
CAUSTICA_CONST BINDING_REF_VISIBLE = 15; // VisiblePoint x ReferenceParams.visibleSlots per pixel, written by the camera pass
CAUSTICA_CONST BINDING_REF_GRID = 16;    // uint: hash-grid heads (ReferenceParams.gridMask + 1 of them), then one link per visible point

CAUSTICA_CONST REF_WORKGROUP = 64;        // 1D workgroups: one camera path or one light path each
CAUSTICA_CONST REF_MAX_PERTURBATIONS = 16; // per shape, held in registers by the root search (crossing.glsl)

// Photon density estimation (docs/reference.md, class (c)): each camera path leaves up to
// ReferenceParams.visibleSlots visible points (at most REF_MAX_VISIBLE_SLOTS, at least 2): slot 0 its
// first receiver when it got there through glass or inside a medium, slots 1.. the first
// interfaces it meets from inside a medium (for the lights' highlight of light that came in
// through glass).
CAUSTICA_CONST REF_MAX_VISIBLE_SLOTS = 4u;
CAUSTICA_CONST REF_VISIBLE_RECEIVER = 0u;   // the receiver's slot and kind
CAUSTICA_CONST REF_VISIBLE_INTERFACE = 1u;  // the first interface's slot; the kind of slots 1..

// ReferenceParams.flags
CAUSTICA_CONST REF_FLAG_LIGHT_TRACE_DIRECT = 1u;  // light paths splat direct light too; camera paths skip NEE (tests)
CAUSTICA_CONST REF_FLAG_NO_LIGHT_NEE = 2u;        // camera paths skip NEE to the lights (tests)

// Where the photons of one directional light start: a rectangle perpendicular to the light,
// behind the bounds, whose projection along the light covers the bounds.
struct ReferenceLaunch {
    vec3 origin;  // corner of the rectangle
    float area;   // m^2
    vec3 edgeU;   // first edge
    float pad0;
    vec3 edgeV;   // second edge
    float pad1;
};

// A point where a camera path needs the light that came through glass: photons that land within
// the pass's radius of it, on the same surface and side, add to its pixel.
struct VisiblePoint {
    vec3 position;     // on the surface
    float object;      // object + 1 (0: no point in this slot this pass)
    vec3 normal;       // facing the camera path's side
    float iorSide;     // index of refraction on that side
    vec3 view;         // towards the camera along the path
    float iorBeyond;   // index of refraction beyond the surface
    vec4 throughput;   // rgb of the camera path up to the point
};

struct ReferenceParams {
    uint maxDepth;          // max path depth
    uint rouletteDepth;     // Russian roulette from this depth
    uint flags;             // REF_FLAG_*
    uint lightCount;
    float searchLeaf;       // leaf width of the root search (m)
    float surfaceOffset;    // m
    float fixedPointScale;  // units of the splat sums per unit of radiance
    float pixelArea;        // on the image plane at distance 1
    vec3 eye;
    float eyeObject;        // the object the eye is in + 1 (0: outside every object)
    uint gridMask;          // hash-grid heads - 1 (a power of two minus one; 0: density estimation off)
    uint visibleSlots;      // visible points per pixel
    uint pad0, pad1;
    ReferenceLaunch launch[MAX_LIGHTS];
};

struct ReferencePush {
    uint pass;    // sample index of the camera pass / light pass
    uint seedLo;
    uint seedHi;
    uint offset;  // first work item (pixel or photon) of this dispatch
    uint count;   // work items in this dispatch
    uint items;   // work items per pass (pixels, or photons of all lights)
    float radius; // photon gather radius of this pass (m)
    uint pad1;
};

#ifdef __cplusplus
static_assert(sizeof(ReferenceLaunch) == 48);
static_assert(sizeof(VisiblePoint) == 64);
static_assert(sizeof(ReferenceParams) == 64 + 48 * MAX_LIGHTS);
static_assert(offsetof(ReferenceParams, launch) == 64 && offsetof(ReferenceParams, eye) == 32 &&
              offsetof(ReferenceParams, gridMask) == 48);
static_assert(offsetof(ReferenceLaunch, area) == 12 && offsetof(VisiblePoint, iorBeyond) == 44);
static_assert(sizeof(ReferencePush) == 32);
}  // namespace caustica::gpu
#endif

#endif  // CAUSTICA_REFERENCE_SHARED_H
