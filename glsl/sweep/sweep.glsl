// Shared by the sweep's compute shaders: bindings, the light-buffer lookups and the planes; the
// evaluation of the packed object trees, the media and the shading models come from scene.glsl.
// See docs/method.md.
#ifndef CAUSTICA_SWEEP_GLSL
#define CAUSTICA_SWEEP_GLSL

#define CAUSTICA_SCENE_UBO  // the sweep binds the scene's uniform buffers too
#include "scene.glsl"
#define CROSSING_PERTURBATIONS SWEEP_SOLVED_PERTURBATIONS
#include "crossing.glsl"

layout(local_size_x = WORKGROUP_X, local_size_y = WORKGROUP_Y) in;

layout(set = 0, binding = BINDING_LIGHT_INTENSITY, rgba32f) uniform image2DArray lightIntensity;
layout(set = 0, binding = BINDING_LIGHT_DIRECTION, rgba32f) uniform image2DArray lightDirection;
layout(set = 0, binding = BINDING_VIEW_POSITION, rgba32f) uniform image2D viewPosition;
layout(set = 0, binding = BINDING_VIEW_DIRECTION, rgba32f) uniform image2D viewDirection;
layout(set = 0, binding = BINDING_VIEW_RADIANCE, rgba32f) uniform image2D viewRadiance;
layout(set = 0, binding = BINDING_VIEW_THROUGHPUT, rgba32f) uniform image2D viewThroughput;

layout(push_constant) uniform PushConstants { SweepPush push; };

// Specialization constants of the sweep (ids in caustica_shared.h; the scene's are in scene.glsl).
layout(constant_id = SPEC_LIGHT_COUNT) const uint LIGHT_COUNT = 0xFFFFFFFFu;
layout(constant_id = SPEC_SKIP_EMPTY_PIXELS) const bool SKIP_EMPTY_PIXELS = false;

uint lightCount() { return LIGHT_COUNT == 0xFFFFFFFFu ? frame.counts.y : LIGHT_COUNT; }

// Narrows [t0, t1] to the part of the ray x + t d inside the box lo..hi (slab method); false
// where none is left.
bool clipToBox(vec3 x, vec3 d, vec3 lo, vec3 hi, inout float t0, inout float t1) {
    for (int k = 0; k < 3; ++k) {
        if (abs(d[k]) < 1e-12) {
            if (x[k] < lo[k] || x[k] > hi[k]) return false;
        } else {
            float ta = (lo[k] - x[k]) / d[k], tb = (hi[k] - x[k]) / d[k];
            t0 = max(t0, min(ta, tb));
            t1 = min(t1, max(ta, tb));
        }
    }
    return t0 <= t1;
}

// The first t >= 0 where the ray x + t d enters an object's box grown by a small margin (0 where
// it is in one); false where it meets none.
bool nextBoxEntry(vec3 x, vec3 d, out float tEnter) {
    float margin = 1e-4 * length(frame.boundsMax.xyz - frame.boundsMin.xyz) + 1e-6;
    tEnter = 3.0e38;
    bool any = false;
    for (uint o = 0u; o < frame.counts.x; ++o) {
        if (!all(lessThanEqual(objectBoxMin(o).xyz, objectBoxMax(o).xyz))) continue;
        float t0 = 0.0, t1 = 3.0e38;
        if (clipToBox(x, d, objectBoxMin(o).xyz - margin, objectBoxMax(o).xyz + margin, t0, t1)) {
            tEnter = min(tEnter, t0);
            any = true;
        }
    }
    return any;
}

// Whether the ray x + t d (t >= 0) meets the box of any object, grown by a small margin: a view
// ray outside every object that meets no box crosses no surface and ends in the environment.
bool rayMeetsObjects(vec3 x, vec3 d) {
    float tEnter;
    return nextBoxEntry(x, d, tEnter);
}

// Whether object o's box meets the box lo..hi.
bool objectBoxMeets(uint o, vec3 lo, vec3 hi) {
    return all(lessThanEqual(objectBoxMin(o).xyz, hi)) && all(greaterThanEqual(objectBoxMax(o).xyz, lo));
}

// Whether the box around segment a-b, grown by `margin`, meets the box of any object.
bool nearObject(vec3 a, vec3 b, float margin) {
    vec3 lo = min(a, b) - margin, hi = max(a, b) + margin;
    for (uint o = 0u; o < frame.counts.x; ++o)
        if (objectBoxMeets(o, lo, hi)) return true;
    return false;
}

// Whether the box around segment a-b, grown by `margin`, meets the box of a transparent object:
// away from them light travels straight and unabsorbed, and the medium need not be sampled.
bool nearTransparent(vec3 a, vec3 b, float margin) {
    if (!HAS_TRANSPARENT) return false;  // specialized: no media at all
    vec3 lo = min(a, b) - margin, hi = max(a, b) + margin;
    for (uint o = 0u; o < frame.counts.x; ++o)
        if (materialAbsorption(objectInfo(o).z).w > 0.0 && objectBoxMeets(o, lo, hi)) return true;
    return false;
}

// ---------------------------------------------------------------------------------------------
// Planes and the light grid.

uint planeCount() { return uint(max(1.0, round(frame.sweep.z))); }
float planeDepth(uint j) { return frame.sweep.x + float(j) * frame.sweep.y; }
float depthOf(vec3 p) { return dot(p - frame.eye.xyz, frame.forward.xyz); }

// The point at continuous grid coordinates f of light `light`'s grid on plane j (texel centres at
// integers; see GpuLight.grid).
vec3 lightGridPoint(vec2 f, uint j, uint light) {
    vec4 g = frame.lights[light].grid;
    vec2 c = g.xy + f * frame.lightGrid.zw + float(j) * g.zw;
    return frame.eye.xyz + c.x * frame.right.xyz + c.y * frame.up.xyz + planeDepth(j) * frame.forward.xyz;
}
vec3 lightTexelPoint(ivec2 t, uint j, uint light) { return lightGridPoint(vec2(t), j, light); }

// Continuous grid coordinates of p on plane j (texel centres at integers).
vec2 lightTexelCoord(vec3 p, uint j, uint light) {
    vec4 g = frame.lights[light].grid;
    vec3 d = p - frame.eye.xyz;
    return (vec2(dot(d, frame.right.xyz), dot(d, frame.up.xyz)) - g.xy - float(j) * g.zw) / frame.lightGrid.zw;
}

ivec2 lightGridSize() { return ivec2(frame.image.zw); }

// The light flux buffer: the ledger, then per light the flux splatted onto the next plane, then
// per light and receiver slot the flux deposited on the receiver (LIGHT_FLUX_CHANNELS floats per
// texel each).
layout(std430, set = 0, binding = BINDING_LIGHT_FLUX) buffer LightFluxBuffer { float lightFlux[]; };

uint lightTexels() { return uint(lightGridSize().x * lightGridSize().y); }
uint texelOffset(ivec2 t) { return uint(t.y * lightGridSize().x + t.x); }
// Index of channel 0 of texel 0 of light `light`'s splat targets, and of its deposits on
// receiver slot `slot`; channel c of texel t is at base + c * lightTexels() + texelOffset(t).
uint planeFluxBase(uint light) { return LIGHT_FLUX_HEADER + light * LIGHT_FLUX_CHANNELS * lightTexels(); }
uint receiverFluxBase(uint light, uint slot) {
    return LIGHT_FLUX_HEADER + (frame.counts.y + light * frame.counts.z + slot) * LIGHT_FLUX_CHANNELS * lightTexels();
}
uint fluxIndex(uint light, uint channel, ivec2 t) { return planeFluxBase(light) + channel * lightTexels() + texelOffset(t); }
bool inLightGrid(ivec2 t) { return all(greaterThanEqual(t, ivec2(0))) && all(lessThan(t, lightGridSize())); }

// The receiver slot of object o (its deposits), -1 where it has none (a transparent object, one
// beyond the slots, or no deposits at all: the backward transport, or they did not fit).
int receiverSlot(int o) {
    if (o < 0) return -1;
    uint s = objectInfo(o).w;
    return s == 0u || s > frame.counts.z ? -1 : int(s) - 1;
}
// Whether light `light` deposits its flux on the receivers (GpuLight.direction.w): where its
// grid is too coarse for the bounds (light nearly across the view), receivers look it up.
bool lightDeposits(uint light) { return frame.counts.z > 0u && frame.lights[light].direction.w > 0.5; }

// Continuous grid coordinates of the column of light `light` through p: p moved along the light's
// direction onto plane 0 (the grid is sheared along the light, so every plane gives the same).
// The deposits on receivers are kept by these coordinates.
vec2 lightColumnCoord(vec3 p, uint light) {
    vec4 g = frame.lights[light].grid;
    vec3 d = p - frame.eye.xyz;
    float s = (depthOf(p) - frame.sweep.x) / frame.sweep.y;
    return (vec2(dot(d, frame.right.xyz), dot(d, frame.up.xyz)) - g.xy - s * g.zw) / frame.lightGrid.zw;
}

// Whether the box around segment a-b, grown by `margin`, meets the box of an object with a
// receiver slot: there a light ray may meet a receiver and deposit its flux.
bool nearReceiver(vec3 a, vec3 b, float margin) {
    if (frame.counts.z == 0u) return false;
    vec3 lo = min(a, b) - margin, hi = max(a, b) + margin;
    for (uint o = 0u; o < frame.counts.x; ++o)
        if (receiverSlot(int(o)) >= 0 && objectBoxMeets(o, lo, hi)) return true;
    return false;
}

// The texel of this invocation of a light pass (push.texels), and whether it is one to run.
ivec2 dispatchTexel(out bool run) {
    ivec2 t = ivec2(gl_GlobalInvocationID.xy) + ivec2(push.texels.xy);
    run = all(lessThan(t, ivec2(push.texels.zw))) && inLightGrid(t);
    return t;
}
// Whether texel t lies in the rectangle r (x0, y0, x1, y1; x1, y1 exclusive), and whether it is
// one of the swept texels of plane push.plane (push.swept, which lies within the grid).
bool inTexelRect(ivec2 t, uvec4 r) { return all(greaterThanEqual(t, ivec2(r.xy))) && all(lessThan(t, ivec2(r.zw))); }
bool sweptTexel(ivec2 t) { return inTexelRect(t, push.swept); }
int lightLayer(uint light, uint j) { return int(2u * light + (j & 1u)); }

// The forward transport's light rays: one per texel of the grid's first plane, each with its own
// position on the plane (grid coordinates), direction and flux (per texel area, through the
// plane), kept for two planes (by parity, one buffer each) so that a pass reads plane j-1 and
// writes plane j.
layout(std430, set = 0, binding = BINDING_LIGHT_RAYS) buffer LightRayBufferEven { vec4 lightRaysEven[]; };
layout(std430, set = 0, binding = BINDING_LIGHT_RAYS_ODD) buffer LightRayBufferOdd { vec4 lightRaysOdd[]; };

struct LightRay {
    vec2 pos;
    vec3 dir;
    vec3 flux;
};

uint lightRayIndex(ivec2 t, uint light) {
    ivec2 size = lightGridSize();
    return (light * uint(size.x * size.y) + uint(t.y * size.x + t.x)) * LIGHT_RAY_VEC4S;
}
LightRay loadLightRay(ivec2 t, uint light, uint j) {
    uint i = lightRayIndex(t, light);
    bool odd = (j & 1u) != 0u;
    vec4 a = odd ? lightRaysOdd[i] : lightRaysEven[i], b = odd ? lightRaysOdd[i + 1u] : lightRaysEven[i + 1u];
    LightRay r;
    r.pos = a.xy;
    r.dir = b.xyz;
    r.flux = vec3(a.zw, b.w);
    return r;
}
void storeLightRay(ivec2 t, uint light, uint j, LightRay r) {
    uint i = lightRayIndex(t, light);
    vec4 a = vec4(r.pos, r.flux.rg), b = vec4(r.dir, r.flux.b);
    if ((j & 1u) != 0u) {
        lightRaysOdd[i] = a;
        lightRaysOdd[i + 1u] = b;
    } else {
        lightRaysEven[i] = a;
        lightRaysEven[i + 1u] = b;
    }
}
bool lightRayAlive(LightRay r) { return max(r.flux.r, max(r.flux.g, r.flux.b)) > 0.0; }

struct LightSample {
    vec3 intensity;  // beam irradiance, on a surface perpendicular to the direction
    vec3 direction;
    float weight;    // how much of the footprint lies outside opaque objects
    // The mean resultant length of the directions of the rays that landed in the texels looked
    // up, 1 for collimated light: about 1 - s^2/2 for an angular spread s (rays meeting near a
    // focus from many directions, beams crossing).
    float coherence;
};

// The medium a light texel lies in, as light_resolve.comp and light_init.comp store it in the
// direction's w (the owning object + 1; 0 outside every object).
float texelMedium(int o) { return float(o + 1); }
const int ANY_MEDIUM = -2;

// Bilinear lookup on plane `plane` that ignores texels inside opaque objects (their validity,
// alpha, is 0), so that light next to a receiver is not darkened by the receiver's inside, and,
// where `medium` is not ANY_MEDIUM, texels in other media than `medium`: the light just outside
// a glass surface is not mixed with the light already refracted inside it (and the reverse),
// which would turn the direction of a sharp highlight. Where no texel around lies in `medium`
// (glass thinner than a texel) all the valid texels count. Outside the grid lies outside the
// bounds, where the light arrives unobstructed.
LightSample lookupLight(vec2 f, uint light, uint plane, int medium) {
    vec2 b = floor(f);
    vec2 w = f - b;
    ivec2 base = ivec2(b);
    int layer = lightLayer(light, plane);
    vec3 sumI[2] = vec3[2](vec3(0.0), vec3(0.0)), sumD[2] = vec3[2](vec3(0.0), vec3(0.0));
    float sumW[2] = float[2](0.0, 0.0), sumC[2] = float[2](0.0, 0.0);
    for (int k = 0; k < 4; ++k) {
        ivec2 o = ivec2(k & 1, k >> 1);
        ivec2 t = base + o;
        float bw = (o.x == 1 ? w.x : 1.0 - w.x) * (o.y == 1 ? w.y : 1.0 - w.y);
        vec4 I, D;
        if (!inLightGrid(t)) {
            I = vec4(frame.lights[light].irradiance.rgb, 1.0);
            D = vec4(frame.lights[light].direction.xyz, texelMedium(-1));
        } else {
            I = imageLoad(lightIntensity, ivec3(t, layer));
            D = imageLoad(lightDirection, ivec3(t, layer));
        }
        float vw = bw * I.a;
        // Set 0: every valid texel; set 1: those in `medium`.
        for (int set = 0; set < 2; ++set) {
            if (set == 1 && (medium == ANY_MEDIUM || D.w != texelMedium(medium))) continue;
            sumI[set] += vw * I.rgb;
            sumD[set] += vw * D.xyz;
            sumC[set] += vw * length(D.xyz);
            sumW[set] += vw;
        }
    }
    int set = sumW[1] > 1e-6 ? 1 : 0;
    LightSample s;
    s.weight = sumW[set];
    s.coherence = 1.0;
    if (sumW[set] > 1e-6) {
        s.intensity = sumI[set] / sumW[set];
        s.direction = length(sumD[set]) > 0.0 ? normalize(sumD[set]) : frame.lights[light].direction.xyz;
        s.coherence = min(sumC[set] / sumW[set], 1.0);  // the texels keep their coherence as their direction's length
    } else {
        s.intensity = vec3(0.0);
        s.direction = frame.lights[light].direction.xyz;
    }
    return s;
}

// The lookup filtered by four bilinear taps at (+-width/2, +-width/2) texels: for width 1 this
// is exactly the 3x3 tent [1 2 1] x [1 2 1] / 16 (width 0: one bilinear lookup). This is the
// paper's filter kernel: it softens shadows and caustics by about `width` texels.
LightSample filteredLight(vec2 f, uint light, uint plane, float width, int medium) {
    if (width <= 0.0) return lookupLight(f, light, plane, medium);
    vec3 sumI = vec3(0.0), sumD = vec3(0.0);
    float sumW = 0.0, sumC = 0.0;
    for (int k = 0; k < 4; ++k) {
        vec2 offset = 0.5 * width * vec2((k & 1) == 0 ? -1.0 : 1.0, (k & 2) == 0 ? -1.0 : 1.0);
        LightSample s = lookupLight(f + offset, light, plane, medium);
        sumI += s.weight * s.intensity;
        sumD += s.weight * s.direction;
        sumC += s.weight * s.coherence;
        sumW += s.weight;
    }
    LightSample r;
    r.weight = 0.25 * sumW;
    r.intensity = sumW > 1e-6 ? sumI / sumW : vec3(0.0);
    r.direction = length(sumD) > 0.0 ? normalize(sumD) : frame.lights[light].direction.xyz;
    r.coherence = sumW > 1e-6 ? sumC / sumW : 1.0;
    return r;
}

// The light arriving at point p (between plane j-1 and plane j) from plane j-1: p is traced back
// along the local light direction onto plane j-1 and looked up there. With the forward (splat)
// transport the filter is applied here, once, rather than on every plane.
LightSample lightAt(vec3 p, uint light, uint j, int medium) {
    uint plane = j - 1u;
    float back = depthOf(p) - planeDepth(plane);
    LightSample s = lookupLight(lightTexelCoord(p, plane, light), light, plane, medium);
    for (int it = 0; it < 2; ++it) {
        float df = max(dot(s.direction, frame.forward.xyz), 1e-3);
        vec2 f = lightTexelCoord(p - s.direction * (back / df), plane, light);
        s = frame.shading.w == float(LIGHT_SPLAT) && it == 1 ? filteredLight(f, light, plane, frame.shading.x, medium)
                                                           : lookupLight(f, light, plane, medium);
    }
    return s;
}

// Whether the column of texel t of light `light` meets receiver o near p: where it crosses the
// tangent plane at p (outward normal nOut) lies just under the surface (a flat receiver, one the
// bounds clip to a thin layer), or the column enters o within three texels of that crossing (a
// curved one). Columns that miss the receiver (beyond the bounds, past an edge, past a ball's
// outline as the light sees it) hold no deposits of its surface around p.
bool columnMeetsReceiver(ivec2 t, vec3 p, vec3 nOut, int o, uint light) {
    vec3 l = frame.lights[light].direction.xyz, c = lightTexelPoint(t, 0u, light);
    float ln = dot(l, nOut);
    // Along the tangent plane (the column grazes it): the column's point nearest p.
    vec3 q = abs(ln) > 1e-3 ? c + l * (dot(p - c, nOut) / ln) : c + l * dot(p - c, l);
    if (classify(q - nOut * (1e-4 * length(frame.boundsMax.xyz - frame.boundsMin.xyz))) == o) return true;
    float reach = 3.0 * max(frame.lightGrid.z, frame.lightGrid.w) / max(abs(ln), 0.2);
    for (int k = 0; k < 16; ++k)
        if (classify(q + l * (reach * ((float(k) + 0.5) / 8.0 - 1.0))) == o) return true;
    return false;
}

// The light of light `light` deposited on receiver o (which has a slot) around p, bilinear in
// the light's column coordinates over the texels whose columns meet the receiver there: the
// irradiance of the receiver's surface (outward normal nOut) and the flux-weighted mean direction
// of the rays that met it there. A column's area on the grid is the surface's area times
// |n.l| / (l.f) for the light's direction l, so a deposit of flux F per texel is the irradiance
// F |n.l| / (l.f), whatever directions the rays had. The scene's `filter` is not applied: each
// deposit is already spread over the ray's footprint, and the deposits are read where the rays
// met the surface, not where a plane cut the beam, so softening them only spreads a caustic.
struct DepositSample {
    vec3 irradiance;
    vec3 direction;
};
DepositSample depositedLight(vec3 p, vec3 nOut, int o, uint light) {
    vec2 f = lightColumnCoord(p, light);
    uint base = receiverFluxBase(light, uint(receiverSlot(o))), c = lightTexels();
    vec2 b = floor(f), w = f - b;
    // Set 0: every texel in the grid; set 1: those whose columns meet the receiver.
    vec3 flux[2] = vec3[2](vec3(0.0), vec3(0.0)), dsum[2] = vec3[2](vec3(0.0), vec3(0.0));
    float sumW[2] = float[2](0.0, 0.0);
    for (int k = 0; k < 4; ++k) {
        ivec2 off = ivec2(k & 1, k >> 1), t = ivec2(b) + off;
        if (!inLightGrid(t)) continue;
        float bw = (off.x == 1 ? w.x : 1.0 - w.x) * (off.y == 1 ? w.y : 1.0 - w.y);
        if (bw <= 0.0) continue;
        uint i = base + texelOffset(t);
        vec3 fl = vec3(lightFlux[i], lightFlux[i + c], lightFlux[i + 2u * c]);
        vec3 ds = vec3(lightFlux[i + 3u * c], lightFlux[i + 4u * c], lightFlux[i + 5u * c]);
        // Rays that travel out of the surface here met another face on the same column (the one
        // the light meets first, an opaque ball's lit side behind its dark side): none of it
        // reaches this face, which counts the texel as dark.
        if (dot(ds, nOut) > 0.0) {
            fl = vec3(0.0);
            ds = vec3(0.0);
        }
        for (int set = 0; set < 2; ++set) {
            if (set == 1 && !columnMeetsReceiver(t, p, nOut, o, light)) continue;
            flux[set] += bw * fl;
            dsum[set] += bw * ds;
            sumW[set] += bw;
        }
    }
    int set = sumW[1] > 1e-6 ? 1 : 0;
    vec3 l = frame.lights[light].direction.xyz;
    DepositSample s;
    s.irradiance = sumW[set] > 1e-6 ? flux[set] / sumW[set] * abs(dot(nOut, l)) / max(dot(l, frame.forward.xyz), 1e-3)
                                    : vec3(0.0);
    s.direction = length(dsum[set]) > 0.0 ? normalize(dsum[set]) : l;
    return s;
}

// Bends direction d over one step of the light pass through the smoothed index field and
// returns the Beer-Lambert and Fresnel transmittance of the straight segment a -> b.
// The optical direction v = n d is advanced by the integrated index gradient and renormalised
// so that |v| = n at the end of the step: the component of n d across the gradient is kept
// exactly, which is Snell's law for a planar interface; where no real direction keeps it, the
// ray is reflected (total internal reflection).
vec3 bend(vec3 d, float nStart, vec3 kick, float nEnd) {
    float kl = length(kick);
    if (kl < 1e-12) return d;
    vec3 g = kick / kl;
    float dn = dot(d, g);
    vec3 dt = nStart * (d - dn * g) / nEnd;  // the tangential part of n d is unchanged by the kick
    float dt2 = dot(dt, dt);
    if (dt2 >= 1.0) return d - 2.0 * dn * g;
    return dt + (dn >= 0.0 ? 1.0 : -1.0) * sqrt(1.0 - dt2) * g;
}

// The fraction of the light entering the last propagateThroughMedia step that was reflected at an
// interface on the way (and so left the light sweep), per channel.
vec3 propagationReflected;

vec3 propagateThroughMedia(vec3 a, vec3 b, inout vec3 d) {
    vec3 transmittance = vec3(1.0);
    propagationReflected = vec3(0.0);
    float width = frame.sweep.w;
    if (!nearTransparent(a, b, width)) return transmittance;
    vec3 seg = b - a;
    float len = length(seg);
    vec3 d0 = d;
    vec4 n0 = indexField(a, width), n1 = indexField(a + 0.5 * seg, width), n2 = indexField(b, width);
    bool bends = HAS_REFRACTION && (n0.w != n1.w || n1.w != n2.w ||
                 dot(n0.xyz, n0.xyz) + dot(n1.xyz, n1.xyz) + dot(n2.xyz, n2.xyz) > 0.0);
    vec3 tau = vec3(0.0);
    if (bends) {
        const int steps = 8;
        float h = len / float(steps);
        vec3 kick = vec3(0.0);  // integral of grad n along the segment
        for (int k = 0; k < steps; ++k) {
            vec3 x = a + seg * ((float(k) + 0.5) / float(steps));
            kick += indexField(x, width).xyz * h;
            tau += absorptionOf(classify(x)) * h;
        }
        d = bend(d, n0.w, kick, n2.w);
    }
    int oa = classify(a), ob = classify(b);
    if (!bends && HAS_ABSORPTION) {  // without absorption tau stays 0
        vec3 sa = absorptionOf(oa), sb = absorptionOf(ob);
        if (oa == ob || sa == sb) {  // one absorption all along (into a receiver, say): nothing to locate
            tau = sa * len;
        } else {  // a sharp step of absorption: locate it, so that stiff media follow exp(-sigma d)
            float lo = 0.0, hi = 1.0;
            for (int k = 0; k < 10; ++k) {
                float m = 0.5 * (lo + hi);
                if (classify(a + m * seg) == oa) lo = m;
                else hi = m;
            }
            float split = 0.5 * (lo + hi);
            tau = sa * (split * len) + sb * ((1.0 - split) * len);
        }
    }
    transmittance *= exp(-tau);
    // Fresnel transmission where the segment crosses into another medium (light reflected there
    // leaves the light sweep; at total internal reflection the bent direction carries it all).
    if (oa != ob && !isOpaque(oa) && !isOpaque(ob)) {
        vec3 nrm = outwardNormal(interfaceObject(oa, ob), b);
        float r = fresnelDielectric(abs(dot(nrm, d0)), iorOf(oa), iorOf(ob));
        if (r < 1.0) {
            propagationReflected = transmittance * r;
            transmittance *= 1.0 - r;
        }
    }
    return transmittance;
}

// Where every shape's perturbations fit the crossing search (crossing.glsl; FrameParams.shapes.x
// says so for the general pipelines) the crossings are solved for, not probed: the owner can only
// change where the ray meets a shape's surface (a quadric's roots in closed form, a perturbed
// shape's sign changes of F' by interval bounds and bisection, as in the reference), an object's
// box or the bounds, so probeOwner finds those places instead of sampling the piece, and nothing
// is left to bisect. (Shapes with more perturbations are probed and bisected.)
bool solvedCrossings() { return MAX_PERTURBATIONS <= SWEEP_SOLVED_PERTURBATIONS || frame.shapes.x != 0u; }
// The light rays solve for their crossings only where every shape is a plain quadric: they look
// one plane step ahead at a time, and over so short a piece four probes of a perturbed shape cost
// less than its interval search (FrameParams.shapes.z says so for the general pipelines).
bool lightSolvesCrossings() { return MAX_PERTURBATIONS == 0u || frame.shapes.z != 0u; }

// The tolerance of solved crossings (metres): a surface within it past a piece's end is crossed on
// that piece, and one within it of a piece's start was crossed before. A light ray restarts on
// every plane from its stored position, which rounding may put on either side of a surface that
// the plane passes through (a flat face parallel to the planes); so a piece ending on a surface
// crosses it, and the next piece takes its medium from just past its start.
float crossingEps() { return 1e-6 * max(1.0, length(frame.boundsMax.xyz - frame.boundsMin.xyz)); }
// The narrowest interval the search for a perturbed shape's surface splits (1e-5 of the bounds'
// diagonal, the reference's own): a shell thinner than it may be stepped over.
float crossingLeaf() { return 1e-5 * length(frame.boundsMax.xyz - frame.boundsMin.xyz); }

// Locates the first change of owner on [a, b] (from `medium` to something else) by bisection;
// returns the new owner, with a, b narrowed around the crossing (a solved
// crossing's bracket is narrow already).
int bisectOwner(inout vec3 a, inout vec3 b, int medium, int objectB, int steps) {
    if (distance(a, b) <= 2.5 * crossingEps()) return objectB;  // solved for: located already
    for (int k = 0; k < steps; ++k) {
        vec3 m = 0.5 * (a + b);
        int om = classify(m);
        if (om == medium) a = m;
        else { b = m; objectB = om; }
    }
    return objectB;
}

// Where on (after, hi] the ray x + s d may change owner, the first place, or -1: the surfaces of
// every shape of every object whose box the ray meets there, where it enters or leaves that box,
// and where it enters or leaves the bounds. Each shape is solved from the ray's point nearest its
// object's box centre: far from the object the terms of the quadratics grow and a grazing chord is
// lost to rounding.
float nextCandidate(vec3 x, vec3 d, float after, float hi) {
    float best = hi;
    bool found = false;
    float leaf = crossingLeaf(), eps = crossingEps();
    for (uint o = 0u; o < frame.counts.x; ++o) {
        vec3 lo = objectBoxMin(o).xyz, hiB = objectBoxMax(o).xyz;
        float margin = 1e-4 * length(hiB - lo) + 1e-6;
        float b0 = 0.0, b1 = 3.0e38;
        if (!clipToBox(x, d, lo - margin, hiB + margin, b0, b1) || !(min(best, b1) > max(after, b0))) continue;
        float e0 = 0.0, e1 = 3.0e38;  // the box itself: classify tests it
        if (clipToBox(x, d, lo, hiB, e0, e1)) {
            if (e0 > after && e0 <= best) { best = e0; found = true; }
            if (e1 > after && e1 <= best) { best = e1; found = true; }
        }
        float s0 = max(0.0, dot(0.5 * (lo + hiB) - x, d));
        vec3 origin = x + d * s0;
        uint first = objectInfo(o).x, count = HAS_CSG ? objectInfo(o).y : 1u;
        for (uint n = first; n < first + count; ++n) {
            uvec4 code = nodeCode(n);
            if (code.x != NODE_SHAPE) continue;
            float from = max(after, b0), to = min(best, b1);
            if (!(to > from)) break;
            if (MAX_PERTURBATIONS == 0u || shapeInfo(code.y).y == 0u) {  // a quadric: its roots
                vec2 r = s0 + quadraticRoots(rayQuadric(shapeQ(code.y), origin, d));
                float root = r.x > from ? r.x : r.y;
                if (root > from && root <= to) {
                    best = root;
                    found = true;
                }
                continue;
            }
            loadShape(code.y, origin, d);
            float tBefore, tAfter;
            if (firstCrossing(from - s0, to - s0, leaf, eps, tBefore, tAfter)) {
                best = s0 + tAfter;
                found = true;
            }
        }
    }
    float e0 = 0.0, e1 = 3.0e38;
    if (clipToBox(x, d, frame.boundsMin.xyz, frame.boundsMax.xyz, e0, e1)) {
        if (e0 > after && e0 <= best) { best = e0; found = true; }
        if (e1 > after && e1 <= best) { best = e1; found = true; }
    }
    return found ? best : -1.0;
}

// probeOwner with solvedCrossings(): the first candidate place on the piece past which the owner
// is another, with a, b just either side of it.
int solvedOwner(vec3 x, vec3 d, float t, int medium, out vec3 a, out vec3 b) {
    float eps = crossingEps();
    float after = eps;
    for (uint k = 0u; k < frame.shapes.y; ++k) {  // at most every candidate
        float s = nextCandidate(x, d, after, t + eps);
        if (s < 0.0) break;
        float past = s + eps;
        int o = classify(x + d * past);
        if (o != medium) {
            a = x + d * max(s - eps, 0.0);
            b = x + d * past;
            return o;
        }
        after = s;
    }
    a = x;
    b = x + d * t;
    return medium;
}

// Looks for a surface on the straight piece x -> x + d t of a ray in `medium`: the owner at the
// first of `probes` evenly spaced points over the part of the piece inside the bounds (outside
// them nothing is inside any object) that lies in another medium, with a, b the probes either
// side of it; `medium` where the whole piece stays in it. A feature thinner than the piece but
// thicker than 1 / probes of it is not stepped over, and the last probe lies just inside the
// bounds where the piece leaves them, so that a receiver the bounds clip to a layer thinner than
// a plane step (a floor) is found where the rays leave through it. With `solve` the crossing is
// solved for instead (solvedOwner).
int probeOwner(vec3 x, vec3 d, float t, int medium, int probes, bool solve, out vec3 a, out vec3 b) {
    if (solve) return solvedOwner(x, d, t, medium, a, b);
    float t0 = 0.0, t1 = t;
    a = x;
    b = x + d * t;
    if (!clipToBox(x, d, frame.boundsMin.xyz, frame.boundsMax.xyz, t0, t1)) return classify(b);  // it misses the bounds
    float end = t1 < t ? mix(t0, t1, 1.0 - 1e-4) : t;
    for (int k = 1; k <= probes; ++k) {
        vec3 y = x + d * mix(t0, end, float(k) / float(probes));
        int o = classify(y);
        if (o != medium) {
            b = y;
            return o;
        }
        a = y;
    }
    if (end < t) {  // beyond the bounds: outside every object
        b = x + d * t;
        return classify(b);
    }
    return medium;
}

// Probes per plane step: light rays look at four points (a quarter step); view rays, which run
// per pixel on every plane, at two (half a step).
const int kLightProbes = 4;
const int kViewProbes = 2;

const int kLightCrossings = 4;  // surfaces one light ray may cross between two planes

// Moves a light ray from x (between the planes) to the plane at depth zj through the media,
// refracting it by Snell's law at every sharp change of index on the way (the exact integral of
// the ray equation across a step of n), reflecting it at total internal reflection, absorbing by
// Beer-Lambert per medium and transmitting 1 - R (Fresnel) at each crossing; the reflected part
// is added to propagationReflected. Each straight piece is probed (probeOwner) and a crossing
// located by bisection. Returns the transmittance; x ends on the plane, or where the ray turned
// back against the sweep (then dot(d, forward) <= 1e-3). A ray that meets a receiver goes on
// to the plane inside it (tracedReceiverHit says where it met it).
// Where the last traceLightToPlane met a receiver (xyz; w the receiver object, -1: none), and
// the transmittance up to there.
vec4 tracedReceiverHit;
vec3 tracedReceiverTransmittance;

vec3 traceLightToPlane(inout vec3 x, inout vec3 d, float zj) {
    vec3 transmittance = vec3(1.0);
    propagationReflected = vec3(0.0);
    tracedReceiverHit = vec4(0.0, 0.0, 0.0, -1.0);
    vec3 fwd = frame.forward.xyz;
    int medium = lightSolvesCrossings() ? classify(x + d * crossingEps()) : classify(x);
    int bisections = int(frame.shading.z);
    for (int crossing = 0; crossing <= kLightCrossings; ++crossing) {
        float df = dot(d, fwd);
        if (df <= 1e-3) return transmittance;  // turned back: the caller books it
        float t = (zj - depthOf(x)) / df;
        if (t <= 0.0) return transmittance;
        vec3 a, b;
        int objectB = probeOwner(x, d, t, medium, kLightProbes, lightSolvesCrossings(), a, b);
        if (objectB == medium || crossing == kLightCrossings) {
            transmittance *= exp(-absorptionOf(medium) * t);
            x += d * t;
            return transmittance;
        }
        objectB = bisectOwner(a, b, medium, objectB, bisections);
        vec3 hit = 0.5 * (a + b);
        transmittance *= exp(-absorptionOf(medium) * length(hit - x));
        if (isOpaque(objectB)) {  // into a receiver: on to the plane, where the resolve absorbs it
            tracedReceiverHit = vec4(hit, float(objectB));
            tracedReceiverTransmittance = transmittance;
            x += d * t;
            return transmittance;
        }
        float n1 = iorOf(medium), n2 = iorOf(objectB);
        vec3 nOut = outwardNormal(interfaceObject(medium, objectB), hit);
        vec3 n = dot(nOut, d) < 0.0 ? nOut : -nOut;  // facing the ray
        float fr = fresnelDielectric(dot(n, -d), n1, n2);
        if (fr >= 1.0) {  // total internal reflection: the ray stays in the medium
            d = reflect(d, n);
            x = a;
        } else {
            propagationReflected += transmittance * fr;
            transmittance *= 1.0 - fr;
            if (n1 != n2) d = refract(d, n, n1 / n2);
            x = b;
            medium = objectB;
        }
    }
    return transmittance;
}

#endif
