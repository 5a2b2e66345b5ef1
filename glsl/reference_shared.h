// Structs and binding numbers of the reference renderer (caustica reference), shared by
// engine/src/reference.cpp and glsl/reference_*.comp. The scene buffers keep bindings 0-5 of
// caustica_shared.h; the reference adds its own buffers at 12-14 (its descriptor set layout is its
// own, so the sweep's images 6-11 are not part of it).
#ifndef CAUSTICA_REFERENCE_SHARED_H
#define CAUSTICA_REFERENCE_SHARED_H

#include "caustica_shared.h"

#ifdef __cplusplus
namespace caustica::gpu {
#endif

CAUSTICA_CONST BINDING_REF_PARAMS = 12;  // ReferenceParams
CAUSTICA_CONST BINDING_REF_CAMERA = 13;  // vec4 x 2 per pixel: (rgb sum of camera-path radiance, samples), (samples seen through glass, 0, 0, 0)
CAUSTICA_CONST BINDING_REF_SPLAT = 14;   // uvec4 x 2 per pixel: 64-bit fixed-point sums (lo.rgb, hi.rgb)

CAUSTICA_CONST REF_WORKGROUP = 64;        // 1D workgroups: one camera path or one light path each
CAUSTICA_CONST REF_MAX_PERTURBATIONS = 16; // per shape, held in registers by the root search

// ReferenceParams.config.z
CAUSTICA_CONST REF_FLAG_LIGHT_TRACE_DIRECT = 1u;  // light paths splat direct light too; camera paths skip NEE (tests)
CAUSTICA_CONST REF_FLAG_NO_LIGHT_NEE = 2u;        // camera paths skip NEE to the lights (tests)

// Where the photons of one directional light start: a rectangle perpendicular to the light,
// behind the bounds, whose projection along the light covers the bounds.
struct ReferenceLaunch {
    vec4 origin;  // xyz corner of the rectangle; w = area (m^2)
    vec4 edgeU;   // xyz first edge
    vec4 edgeV;   // xyz second edge
};

struct ReferenceParams {
    uvec4 config;  // x = max path depth, y = Russian roulette from this depth, z = flags, w = light count
    vec4 trace;    // x = leaf width of the root search (m), y = surface offset (m), z = fixed-point scale, w = pixel area on the image plane at distance 1
    vec4 eye;      // xyz eye; w = object the eye is in + 1 (0: outside every object)
    ReferenceLaunch launch[MAX_LIGHTS];
};

struct ReferencePush {
    uint pass;    // sample index of the camera pass / light pass
    uint seedLo;
    uint seedHi;
    uint offset;  // first work item (pixel or photon) of this dispatch
    uint count;   // work items in this dispatch
    uint items;   // work items per pass (pixels, or photons of all lights)
    uint pad0;
    uint pad1;
};

#ifdef __cplusplus
static_assert(sizeof(ReferenceLaunch) == 48);
static_assert(sizeof(ReferenceParams) == 48 + 48 * MAX_LIGHTS);
static_assert(offsetof(ReferenceParams, launch) == 48);
static_assert(sizeof(ReferencePush) == 32);
}  // namespace caustica::gpu
#endif

#endif  // CAUSTICA_REFERENCE_SHARED_H
