// The reference renderer's shared code: its bindings, random numbers, the robust ray-surface
// search, the interaction events along a ray and the sampling of the receiver BRDF. The scene and
// the shading models (F', classify, Fresnel, GGX, the Schlick receiver) come from scene.glsl, so
// the reference and the sweep evaluate exactly the same scene and materials. See docs/reference.md.
#ifndef CAUSTICA_REFERENCE_GLSL
#define CAUSTICA_REFERENCE_GLSL

#include "scene.glsl"
#include "reference_shared.h"

layout(local_size_x = REF_WORKGROUP) in;

layout(std430, set = 0, binding = BINDING_REF_PARAMS) readonly buffer ReferenceParamBuffer { ReferenceParams ref; };
layout(std430, set = 0, binding = BINDING_REF_CAMERA) buffer CameraAccumulation { vec4 cameraSum[]; };
layout(std430, set = 0, binding = BINDING_REF_SPLAT) buffer SplatAccumulation { uvec4 splatSum[]; };
layout(std430, set = 0, binding = BINDING_REF_VISIBLE) buffer VisiblePoints { VisiblePoint visible[]; };
layout(std430, set = 0, binding = BINDING_REF_GRID) buffer VisibleGrid { uint grid[]; };

layout(push_constant) uniform ReferencePushConstants { ReferencePush push; };

const float INF = 1e30;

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

bool densityEstimation() { return ref.grid.x != 0u; }

ivec3 gridCell(vec3 p) { return ivec3(floor(p / (2.0 * push.radius))); }

uint gridHash(ivec3 c) {
    return pcgHash(uint(c.x) ^ pcgHash(uint(c.y) ^ pcgHash(uint(c.z)))) & ref.grid.x;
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
// One shape along a ray x + t d: the base quadric and every perturbation are quadratics in t
// (coefficients A t^2 + B t + C, exact), so F'(t) = F(t) + sum f_i max(Q_i(t), 0)^3 is piecewise
// polynomial of degree <= 6 and its range over an interval is bounded by interval arithmetic.

vec3 shapeBase;
vec4 shapePert[REF_MAX_PERTURBATIONS];  // xyz quadratic, w = form factor
int shapePertCount;

vec3 rayQuadric(mat4 q, vec3 o, vec3 d) {
    vec4 h = vec4(o, 1.0), e = vec4(d, 0.0);
    vec4 qh = q * h, qe = q * e;
    return vec3(dot(e, qe), 2.0 * dot(e, qh), dot(h, qh));
}

void loadShape(uint s, vec3 o, vec3 d) {
    shapeBase = rayQuadric(shapeQ(s), o, d);
    uvec4 info = shapeInfo(s);
    shapePertCount = min(int(info.y), int(REF_MAX_PERTURBATIONS));
    for (int i = 0; i < shapePertCount; ++i) {
        uint k = info.x + uint(i);
        shapePert[i] = vec4(rayQuadric(perturbationQ(k), o, d), perturbationFactor(k).x);
    }
}

float quadAt(vec3 c, float t) { return (c.x * t + c.y) * t + c.z; }

// Exact range of a quadratic over [lo, hi].
vec2 quadRange(vec3 c, float lo, float hi) {
    float a = quadAt(c, lo), b = quadAt(c, hi);
    vec2 r = vec2(min(a, b), max(a, b));
    if (c.x != 0.0) {
        float tv = -c.y / (2.0 * c.x);
        if (tv > lo && tv < hi) {
            float v = quadAt(c, tv);
            r = vec2(min(r.x, v), max(r.y, v));
        }
    }
    return r;
}

float shapeAt(float t) {
    float f = quadAt(shapeBase, t);
    for (int i = 0; i < shapePertCount; ++i) {
        float q = quadAt(shapePert[i].xyz, t);
        if (q > 0.0) f += shapePert[i].w * q * q * q;
    }
    return f;
}

// A bound on F' over [lo, hi] (each term's exact range, summed: conservative).
vec2 shapeRange(float lo, float hi) {
    vec2 r = quadRange(shapeBase, lo, hi);
    for (int i = 0; i < shapePertCount; ++i) {
        vec2 q = max(quadRange(shapePert[i].xyz, lo, hi), vec2(0.0));
        vec2 cube = q * q * q;
        float f = shapePert[i].w;
        r += f >= 0.0 ? f * cube : f * cube.yx;
    }
    // Widen by the rounding of float arithmetic, so that no interval is dropped by a rounding.
    float slack = 1e-6 * (abs(r.x) + abs(r.y));
    return vec2(r.x - slack, r.y + slack);
}

const int kSearchStack = 26;

// First sign change of F' on (a, b]: depth-first, left-first subdivision that drops every
// interval whose bound excludes zero, down to intervals of width `leaf`, then bisection. A crossing
// pair closer than `leaf` (a feature thinner than that) can be missed; nothing wider can.
// Refines a sign change of F' on [lo, hi] by bisection.
void bisectCrossing(float lo, float hi, bool inLo, out float tBefore, out float tAfter) {
    for (int k = 0; k < 40; ++k) {
        float mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi) break;
        if ((shapeAt(mid) > 0.0) == inLo) lo = mid;
        else hi = mid;
    }
    tBefore = lo;
    tAfter = hi;
}

// A shape without perturbations is a quadratic in t: its crossings are its simple roots, found in
// closed form (the numerically stable pair q / A, C / q), each confirmed by the signs of F' on
// either side and refined by bisection.
bool quadricCrossing(float a, float b, float leaf, out float tBefore, out float tAfter) {
    float A = shapeBase.x, B = shapeBase.y, C = shapeBase.z;
    float r0 = INF, r1 = INF;
    if (abs(A) <= 1e-12 * (abs(B) + abs(C))) {
        if (B != 0.0) r0 = -C / B;
    } else {
        float disc = B * B - 4.0 * A * C;
        if (disc < 0.0) return false;
        float q = -0.5 * (B + (B >= 0.0 ? 1.0 : -1.0) * sqrt(disc));
        if (q != 0.0) {
            r0 = q / A;
            r1 = C / q;
        } else {
            r0 = 0.0;  // B = C = 0: a double root at 0, no crossing
        }
        if (r1 < r0) { float s = r0; r0 = r1; r1 = s; }
    }
    for (int k = 0; k < 2; ++k) {
        float r = k == 0 ? r0 : r1;
        if (!(r > a - leaf) || !(r <= b + leaf)) continue;
        float lo = max(a, r - leaf), hi = min(b, r + leaf);
        if (!(hi > lo)) continue;
        bool inLo = shapeAt(lo) > 0.0, inHi = shapeAt(hi) > 0.0;
        if (inLo == inHi) continue;  // a touch (double root), or not past a yet
        bisectCrossing(lo, hi, inLo, tBefore, tAfter);
        return true;
    }
    return false;
}

bool firstCrossing(float a, float b, float leaf, out float tBefore, out float tAfter) {
    tBefore = INF;
    tAfter = INF;
    if (!(b > a)) return false;
    if (shapePertCount == 0) return quadricCrossing(a, b, leaf, tBefore, tAfter);
    leaf = max(leaf, (b - a) * (1.0 / 4194304.0));  // 2^22: the stack is deep enough for this
    float stackLo[kSearchStack], stackHi[kSearchStack];
    int sp = 0;
    stackLo[0] = a;
    stackHi[0] = b;
    sp = 1;
    while (sp > 0) {
        --sp;
        float lo = stackLo[sp], hi = stackHi[sp];
        vec2 r = shapeRange(lo, hi);
        if (r.x > 0.0 || r.y < 0.0) continue;
        if (hi - lo <= leaf || sp + 2 > kSearchStack) {
            float flo = shapeAt(lo), fhi = shapeAt(hi);
            bool inLo = flo > 0.0, inHi = fhi > 0.0;
            if (inLo == inHi) continue;  // a touch, or a feature thinner than the leaf
            bisectCrossing(lo, hi, inLo, tBefore, tAfter);
            return true;
        }
        float mid = 0.5 * (lo + hi);
        stackLo[sp] = mid;
        stackHi[sp] = hi;
        ++sp;
        stackLo[sp] = lo;
        stackHi[sp] = mid;
        ++sp;
    }
    return false;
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

float surfaceOffset() { return ref.trace.y; }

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

Event faceEvent(vec3 x, vec3 d, float t, int medium, int owner) {
    Event e;
    e.hit = true;
    e.t = t;
    e.tBefore = t;
    e.tAfter = t;
    e.owner = owner;
    vec3 n = boundsFaceNormal(x + d * t);
    e.normal = dot(n, d) < 0.0 ? n : -n;
    return e;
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
    float leaf = ref.trace.x;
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
            for (uint o = 0u; o < frame.counts.x; ++o) {
                vec2 ob = boxSlab(x, d, objectBoxMin(o).xyz, objectBoxMax(o).xyz);
                float lo = max(t, ob.x), hi = min(best, ob.y);
                if (!(hi > lo)) continue;
                uint first = objectInfo(o).x, count = objectInfo(o).y;
                for (uint n = first; n < first + count; ++n) {
                    uvec4 code = nodeCode(n);
                    if (code.x != NODE_SHAPE) continue;
                    loadShape(code.y, x, d);
                    float tb, ta;
                    if (firstCrossing(lo, hi, leaf, tb, ta)) {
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
// The receiver BRDF (scene.glsl's receiverBrdfCos) and its sampling: a mixture of the cosine
// lobe (weight s) and Schlick's distribution of half vectors, which is GGX with alpha^2 = s.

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
// receiverBrdfCos / pdf, zero where the sample falls below the surface. The BRDF is symmetric,
// so light paths use it with v = the direction the light came from.
vec3 sampleReceiver(vec3 albedo, float s, vec3 n, vec3 v, out vec3 l) {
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
    vec3 w = receiverBrdfCos(albedo, s, n, v, l) / pdf;
    return all(lessThan(abs(w), vec3(1e30))) ? w : vec3(0.0);
}

// Russian roulette on the path throughput; false: the path ends.
bool survive(inout vec3 beta, int depth) {
    if (depth < int(ref.config.y)) return true;
    float q = min(max(max(beta.r, beta.g), beta.b), 0.95);
    if (!(q > 0.0) || rand() >= q) return false;
    beta /= q;
    return true;
}

int eyeMedium() { return int(ref.eye.w) - 1; }

#endif
