// The reference renderer's shared code: its bindings, random numbers, the robust ray-surface
// search, the interaction events along a ray and the sampling of the receiver BRDF. The scene and
// the shading models (F', classify, Fresnel, GGX, the Schlick receiver) come from scene.glsl, so
// the reference and the sweep evaluate exactly the same scene and materials. See docs/reference.md.
#ifndef CAUSTICA_REFERENCE_GLSL
#define CAUSTICA_REFERENCE_GLSL

#include "scene.glsl"
#include "reference_shared.h"
#define CROSSING_PERTURBATIONS REF_MAX_PERTURBATIONS
#include "crossing.glsl"

layout(local_size_x = REF_WORKGROUP) in;

layout(std430, set = 0, binding = BINDING_REF_PARAMS) readonly buffer ReferenceParamBuffer { ReferenceParams ref; };
layout(std430, set = 0, binding = BINDING_REF_CAMERA) buffer CameraAccumulation { vec4 cameraSum[]; };
layout(std430, set = 0, binding = BINDING_REF_SPLAT) buffer SplatAccumulation { uvec4 splatSum[]; };
layout(std430, set = 0, binding = BINDING_REF_VISIBLE) buffer VisiblePoints { VisiblePoint visible[]; };
layout(std430, set = 0, binding = BINDING_REF_GRID) buffer VisibleGrid { uint grid[]; };

layout(push_constant) uniform ReferencePushConstants { ReferencePush push; };

// ---------------------------------------------------------------------------------------------
// Random numbers: a PCG32 stream per work item, keyed by (seed, pass, item, stream), so that a
// render is the same for a seed however its passes are split into submissions.

uint pcgHash(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

uint rngState;

void rngInit(uint item, uint stream) {
    rngState = pcgHash(item ^ pcgHash(push.pass ^ pcgHash(stream ^ pcgHash(push.seedLo ^ pcgHash(push.seedHi)))));
}

float rand() {
    rngState = rngState * 747796405u + 2891336453u;
    uint word = ((rngState >> ((rngState >> 28u) + 4u)) ^ rngState) * 277803737u;
    word = (word >> 22u) ^ word;
    return float(word >> 8) * (1.0 / 16777216.0);  // [0, 1)
}

// ---------------------------------------------------------------------------------------------
// The hash grid of visible points: cells twice the pass's photon radius wide, so that the points
// within the radius of a photon lie in at most 2 x 2 x 2 cells. Each cell's head (grid[hash]) is
// the first point in it plus one (0: none), and grid[heads + point] links to the next.

bool densityEstimation() { return ref.gridMask != 0u; }

ivec3 gridCell(vec3 p) { return ivec3(floor(p / (2.0 * push.radius))); }

uint gridHash(ivec3 c) {
    return pcgHash(uint(c.x) ^ pcgHash(uint(c.y) ^ pcgHash(uint(c.z)))) & ref.gridMask;
}

// ---------------------------------------------------------------------------------------------
// Boxes.

// Entry and exit distances of the ray through the box (entry > exit: a miss).
vec2 boxSlab(vec3 o, vec3 d, vec3 lo, vec3 hi) {
    vec3 inv = 1.0 / mix(d, vec3(1e-30), lessThan(abs(d), vec3(1e-30)));
    vec3 t0 = (lo - o) * inv, t1 = (hi - o) * inv;
    vec3 tmin = min(t0, t1), tmax = max(t0, t1);
    return vec2(max(max(tmin.x, tmin.y), tmin.z), min(min(tmax.x, tmax.y), tmax.z));
}

// Outward normal of the bounds' face nearest to p.
vec3 boundsFaceNormal(vec3 p) {
    vec3 lo = abs(p - frame.boundsMin.xyz), hi = abs(frame.boundsMax.xyz - p);
    vec3 n = vec3(-1.0, 0.0, 0.0);
    float best = lo.x;
    if (hi.x < best) { best = hi.x; n = vec3(1.0, 0.0, 0.0); }
    if (lo.y < best) { best = lo.y; n = vec3(0.0, -1.0, 0.0); }
    if (hi.y < best) { best = hi.y; n = vec3(0.0, 1.0, 0.0); }
    if (lo.z < best) { best = lo.z; n = vec3(0.0, 0.0, -1.0); }
    if (hi.z < best) { best = hi.z; n = vec3(0.0, 0.0, 1.0); }
    return n;
}

// ---------------------------------------------------------------------------------------------
// Events: the first change of the owning object (classify) along a ray.

struct Event {
    bool hit;      // false: the ray left the bounds through air
    float t;       // distance to the interface (midpoint of the final bracket)
    float tBefore; // last distance on the ray's side
    float tAfter;  // first distance on the far side
    int owner;     // object on the far side (-1: none)
    vec3 normal;   // unit normal of the interface, facing the side the ray came from
};

float surfaceOffset() { return ref.surfaceOffset; }

Event noEvent() {
    Event e;
    e.hit = false;
    e.t = INF;
    e.tBefore = INF;
    e.tAfter = INF;
    e.owner = -1;
    e.normal = vec3(0.0, 0.0, 1.0);
    return e;
}

// An interaction at t without a bracket around it (a clipped face, a mesh triangle), with the
// normal facing the ray.
Event eventAt(float t, int owner, vec3 normalFacingRay) {
    Event e;
    e.hit = true;
    e.t = t;
    e.tBefore = t;
    e.tAfter = t;
    e.owner = owner;
    e.normal = normalFacingRay;
    return e;
}

Event faceEvent(vec3 x, vec3 d, float t, int medium, int owner) {
    vec3 n = boundsFaceNormal(x + d * t);
    return eventAt(t, owner, dot(n, d) < 0.0 ? n : -n);
}

const int kMaxCrossingsPerSearch = 64;

// The first interaction along x + t d, t in (0, tMax], for a ray travelling in `medium`. x must
// lie inside the bounds or on their boundary. Leaving the bounds from inside an object is an
// interaction with the clipped face; entering an object where the ray enters the bounds is one
// too (`entering`: x is the ray's entry point into the bounds).
Event traceEvent(vec3 x, vec3 d, int medium, float tMax, bool entering) {
    float offset = surfaceOffset();
    vec2 slab = boxSlab(x, d, frame.boundsMin.xyz, frame.boundsMax.xyz);
    float tExit = min(slab.y, tMax);
    // The first mesh triangle inside the bounds: no crossing past it counts (meshes are opaque).
    MeshHit meshHit;
    int meshOwner = -1;
    if (sceneHasMeshes() && tExit > max(slab.x, 0.0) && meshIntersect(x, d, max(slab.x, 0.0), tExit, meshHit)) {
        tExit = meshHit.t;
        meshOwner = meshObjectOf(meshHit);
        meshHitSurface = meshSurfaceOf(meshHit, d);
    }
    float leaf = ref.searchLeaf;
    float t = 0.0;
    // Entering the bounds is the first candidate: there the ray may enter a clipped object. Every
    // candidate goes through the one classify below (one inlined copy of the object programs).
    bool candidateFace = entering;
    for (int iteration = 0; iteration < kMaxCrossingsPerSearch; ++iteration) {
        float best = tExit, bestBefore = tExit;
        bool found = candidateFace;
        if (candidateFace) {
            best = 0.0;
            bestBefore = 0.0;
        } else if (tExit > t) {
            for (uint o = 0u; o < fieldObjectCount(); ++o) {
                vec2 ob = boxSlab(x, d, objectBoxMin(o).xyz, objectBoxMax(o).xyz);
                float lo = max(t, ob.x), hi = min(best, ob.y);
                if (!(hi > lo)) continue;
                uint first = objectFirstNode(o), count = objectNodeCount(o);
                for (uint n = first; n < first + count; ++n) {
                    uint op = nodeOpcode(n), shape = nodeShape(n);
                    if (op != NODE_SHAPE) continue;
                    loadShape(shape, x, d);
                    float tb, ta;
                    if (firstCrossing(lo, hi, leaf, 0.0, tb, ta)) {
                        best = ta;
                        bestBefore = tb;
                        hi = ta;
                        found = true;
                    }
                }
            }
        }
        if (!found) break;
        int owner = classify(x + d * (best + offset));
        if (owner != medium) {
            Event e;
            e.hit = true;
            e.tBefore = bestBefore;
            e.tAfter = best;
            e.t = 0.5 * (bestBefore + best);
            e.owner = owner;
            vec3 p = x + d * e.t;
            vec3 n = candidateFace ? boundsFaceNormal(p) : outwardNormal(interfaceObject(medium, owner), p);
            e.normal = dot(n, d) < 0.0 ? n : -n;
            return e;
        }
        candidateFace = false;
        t = best;
    }
    if (meshOwner >= 0) return eventAt(tExit, meshOwner, meshHitSurface.nOut);  // nOut: on the ray's side
    // No interface before tExit: the ray leaves the bounds (or reaches tMax). Leaving them from
    // inside an object is crossing its clipped face.
    if (medium >= 0 && slab.y <= tMax) return faceEvent(x, d, max(slab.y, 0.0), medium, -1);
    return noEvent();
}

// Moves x onto the bounds along d when it lies outside them; false when the ray misses them.
bool enterBounds(inout vec3 x, vec3 d, out bool entering) {
    entering = false;
    if (inBounds(x)) return true;
    vec2 slab = boxSlab(x, d, frame.boundsMin.xyz, frame.boundsMax.xyz);
    if (slab.x > slab.y || slab.y <= 0.0) return false;
    x += d * max(slab.x, 0.0);
    entering = true;
    return true;
}

// True when the straight segment from x (in `medium`) along d over `distance` meets no interface:
// shadow rays and eye connections. A segment that meets any object is blocked.
bool unoccluded(vec3 x, vec3 d, int medium, float distance) {
    Event e = traceEvent(x, d, medium, distance, false);
    return !e.hit;
}

// ---------------------------------------------------------------------------------------------
// The receiver BRDF (scene.glsl's materialBrdfCos) and its sampling: a mixture of the cosine
// lobe (weight s) and Schlick's distribution of half vectors, which is GGX with alpha^2 = s
// (for a coated receiver s = roughness^2, its coat's highlight).

vec3 tangentToWorld(vec3 n, vec3 local) {
    vec3 a = abs(n.x) > 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 t = normalize(cross(a, n));
    vec3 b = cross(n, t);
    return local.x * t + local.y * b + local.z * n;
}

vec3 sampleCosine(vec3 n) {
    float u1 = rand(), u2 = rand();
    float r = sqrt(u1), phi = 2.0 * PI * u2;
    return tangentToWorld(n, vec3(r * cos(phi), r * sin(phi), sqrt(max(0.0, 1.0 - u1))));
}

float cosineLobeWeight(float s) { return s >= 1.0 ? 1.0 : clamp(s, 0.1, 0.9); }

float receiverPdf(float s, vec3 n, vec3 v, vec3 l) {
    float nl = dot(n, l);
    if (nl <= 0.0) return 0.0;
    float pd = cosineLobeWeight(s);
    float pdf = pd * nl / PI;
    if (pd < 1.0) {
        vec3 h = normalize(v + l);
        float r = max(s, 1e-3);
        float nh = max(dot(n, h), 0.0);
        pdf += (1.0 - pd) * schlickZ(nh, r) * nh / (4.0 * max(abs(dot(v, h)), 1e-7));
    }
    return pdf;
}

// Samples a direction l for the receiver at normal n seen from v (both unit, n.v > 0); returns
// materialBrdfCos / pdf, zero where the sample falls below the surface. The BRDF is symmetric,
// so light paths use it with v = the direction the light came from.
vec3 sampleReceiver(GpuMaterial m, vec3 n, vec3 v, out vec3 l) {
    float s = HAS_COATED && m.coat > 1.0 ? m.roughness * m.roughness : m.schlick;
    float pd = cosineLobeWeight(s);
    if (rand() < pd) {
        l = sampleCosine(n);
    } else {
        float r = max(s, 1e-3);
        float u1 = rand(), u2 = rand();
        float cos2 = (1.0 - u1) / (1.0 + (r - 1.0) * u1);
        float cosH = sqrt(clamp(cos2, 0.0, 1.0)), sinH = sqrt(clamp(1.0 - cos2, 0.0, 1.0));
        float phi = 2.0 * PI * u2;
        vec3 h = tangentToWorld(n, vec3(sinH * cos(phi), sinH * sin(phi), cosH));
        l = reflect(-v, h);
    }
    float pdf = receiverPdf(s, n, v, l);
    if (!(pdf > 0.0)) return vec3(0.0);
    vec3 w = materialBrdfCos(m, n, v, l) / pdf;
    return all(lessThan(abs(w), vec3(1e30))) ? w : vec3(0.0);
}

// Russian roulette on the path throughput; false: the path ends.
bool survive(inout vec3 beta, int depth) {
    if (depth < int(ref.rouletteDepth)) return true;
    float q = min(max(max(beta.r, beta.g), beta.b), 0.95);
    if (!(q > 0.0) || rand() >= q) return false;
    beta /= q;
    return true;
}

int eyeMedium() { return int(ref.eyeObject) - 1; }

// ---------------------------------------------------------------------------------------------
// Participating media (paper eq. 3-4): free flights by delta tracking.

// Whether paths in `medium` fly through it by delta tracking (it scatters or emits); otherwise
// Beer-Lambert over the whole segment is exact.
// The largest emission of `medium` anywhere inside it (its transfer function's, if it has one).
vec3 emissionBound(int medium) {
    if (medium < 0 || !HAS_EMISSION) return vec3(0.0);
    return transferMax(medium, TRANSFER_EMISSION, materialEmission(materialOf(medium)));
}
// Whether a path through `medium` is tracked (it scatters or emits somewhere inside it).
bool trackedMedium(int medium) {
    if (medium < 0 || (!HAS_SCATTERING && !HAS_EMISSION)) return false;
    vec3 s = HAS_SCATTERING ? transferMax(medium, TRANSFER_SCATTERING, scatteringOf(medium)) : vec3(0.0);
    return any(greaterThan(s, vec3(0.0))) || any(greaterThan(emissionBound(medium), vec3(0.0)));
}

const int FLIGHT_SURFACE = 0;    // the path reached the surface at tSurface
const int FLIGHT_SCATTERED = 1;  // it scatters at x + d t
const int FLIGHT_ABSORBED = 2;   // it ends, absorbed

// Delta tracking (Woodcock) of a path in `medium` from x along d, up to the surface at tSurface:
// tentative collisions at the rate of the majorant (the largest channel of extinctionBound),
// each an absorption, a scattering or a null collision with the probabilities of the channels'
// mean coefficients at the point (absorptionAt, scatteringAt, the majorant's rest), beta taking
// each channel's ratio to that mean (spectral tracking: unbiased per channel). The medium's
// emission is gathered at every tentative collision as beta E / majorant (the collision
// estimator of the integral of the transmittance times E) into `emitted`. A medium that emits but
// neither absorbs nor scatters gets a majorant of its own (only null collisions, at 16 per bounds'
// diagonal), so that its emission is gathered.
int deltaTrack(vec3 x, vec3 d, int medium, float tSurface, inout vec3 beta, inout vec3 emitted, out float t) {
    vec3 bound = extinctionBound(medium);
    float majorant = max(max(bound.r, bound.g), bound.b);
    if (any(greaterThan(emissionBound(medium), vec3(0.0))))
        majorant = max(majorant, 16.0 / length(frame.boundsMax.xyz - frame.boundsMin.xyz));
    t = 0.0;
    if (!(majorant > 0.0)) return FLIGHT_SURFACE;
    for (int k = 0; k < 100000; ++k) {
        t -= log(1.0 - rand()) / majorant;
        if (t >= tSurface) return FLIGHT_SURFACE;
        vec3 p = x + d * t;
        if (HAS_EMISSION) emitted += beta * emissionAt(medium, p) / majorant;
        vec3 sa = absorptionAt(medium, p), ss = scatteringAt(medium, p);
        vec3 sn = max(vec3(majorant) - sa - ss, vec3(0.0));
        float pa = (sa.r + sa.g + sa.b) / (3.0 * majorant), ps = (ss.r + ss.g + ss.b) / (3.0 * majorant);
        float u = rand();
        if (u < pa) return FLIGHT_ABSORBED;
        if (u < pa + ps) {
            beta *= ss / (ps * majorant);
            return FLIGHT_SCATTERED;
        }
        beta *= sn / max((1.0 - pa - ps) * majorant, 1e-30);
    }
    return FLIGHT_ABSORBED;
}

// What a shadow ray keeps over a straight piece of length len in `medium` (homogeneous media:
// exp(-sigma_t len) at the piece's middle; a graded medium would need ratio tracking).
vec3 shadowTransmittance(int medium, vec3 x, vec3 d, float len) {
    if (medium < 0) return vec3(1.0);
    return exp(-extinctionAt(medium, x + d * (0.5 * len)) * len);
}

#endif
