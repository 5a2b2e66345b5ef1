// What the forward transport's light passes share (light_splat.comp, light_straight.comp): the
// splat of a ray's flux over its footprint, the ledger, and where a ray lands going straight on.
#ifndef CAUSTICA_LIGHT_GLSL
#define CAUSTICA_LIGHT_GLSL
#extension GL_EXT_shader_atomic_float : require

#include "sweep.glsl"

// Tent weight of tap k around x with half-width h.
float tent(float k, float x, float h) { return max(0.0, 1.0 - abs(k - x) / h); }

// Adds w times the flux (and its luminance times the direction) to texel t of the targets at
// `base` (planeFluxBase or receiverFluxBase). On plane j, flux landing outside the resolved
// texels (push.resolved, within the swept ones) is read by no lookup: outside the swept texels it
// has left the bounds (it was refracted inside them) and never comes back.
void splat(uint base, bool onPlane, ivec2 t, float w, vec3 flux, vec3 d) {
    if (w <= 0.0 || (onPlane ? !inTexelRect(t, push.resolved) : !inLightGrid(t))) return;
    float lum = dot(flux, vec3(1.0 / 3.0));
    uint i = base + texelOffset(t), c = lightTexels();
    atomicAdd(lightFlux[i], w * flux.r);
    atomicAdd(lightFlux[i + c], w * flux.g);
    atomicAdd(lightFlux[i + 2u * c], w * flux.b);
    atomicAdd(lightFlux[i + 3u * c], w * lum * d.x);
    atomicAdd(lightFlux[i + 4u * c], w * lum * d.y);
    atomicAdd(lightFlux[i + 5u * c], w * lum * d.z);
}

// Splats the flux over the tent of half-width h around f (grid coordinates), normalised so that
// all of it lands.
void splatTent(uint base, bool onPlane, vec2 f, vec2 h, vec3 flux, vec3 d) {
    // The taps with weight: |k - f| < h.
    ivec2 lo = ivec2(floor(f - h)) + 1, hi = ivec2(ceil(f + h)) - 1;
    // None of it lands on a resolved texel: nothing to add.
    if (onPlane && (any(greaterThanEqual(lo, ivec2(push.resolved.zw))) || any(lessThan(hi, ivec2(push.resolved.xy)))))
        return;
    float sumX = 0.0, sumY = 0.0;
    for (int x = lo.x; x <= hi.x; ++x) sumX += tent(float(x), f.x, h.x);
    for (int y = lo.y; y <= hi.y; ++y) sumY += tent(float(y), f.y, h.y);
    if (sumX <= 0.0 || sumY <= 0.0) return;
    for (int y = lo.y; y <= hi.y; ++y) {
        float wy = tent(float(y), f.y, h.y) / sumY;
        if (wy <= 0.0) continue;
        for (int x = lo.x; x <= hi.x; ++x) splat(base, onPlane, ivec2(x, y), wy * tent(float(x), f.x, h.x) / sumX, flux, d);
    }
}

// Light that was not refracted lands on its own texel: snap float noise away, so that one texel
// takes the flux instead of four.
vec2 snapToTexel(vec2 f) {
    vec2 nearest = round(f);
    return all(lessThan(abs(f - nearest), vec2(1e-3))) ? nearest : f;
}

// Books light the transport cannot follow (luminance) in the ledger of light `light`.
void book(uint light, uint entry, vec3 flux) {
    float lum = dot(flux, vec3(1.0 / 3.0));
    if (lum > 0.0) atomicAdd(lightFlux[light * LIGHT_LEDGER_FLOATS + entry], lum);
}

// Where a ray of plane j-1 lands on plane j if it goes straight on (grid coordinates): the grid is
// sheared along the light, so light that is not refracted stays on its texel.
vec2 straightOn(LightRay r, uint light) {
    float df = max(dot(r.dir, frame.forward.xyz), 1e-3);
    vec2 lateral = vec2(dot(r.dir, frame.right.xyz), dot(r.dir, frame.up.xyz)) * (frame.planeSpacing / df);
    return r.pos + (lateral - frame.lights[light].gridShear) / frame.lightTexel;
}

// The queues of light_classify.comp: per light, plane and queue the rays counted, then per light
// and queue the rays (their first texels, y * width + x) of the plane being stepped.
layout(std430, set = 0, binding = BINDING_LIGHT_QUEUE) buffer LightQueueBuffer { uint lightQueue[]; };
layout(std430, set = 0, binding = BINDING_LIGHT_QUEUE_DISPATCH) buffer LightQueueDispatchBuffer { uint lightQueueDispatch[]; };

uint queueSlot(uint light, uint j, uint queue) { return (light * planeCount() + j) * LIGHT_QUEUES + queue; }
uint queueEntry(uint light, uint queue, uint i) {
    return frame.lightCount * planeCount() * LIGHT_QUEUES + (light * LIGHT_QUEUES + queue) * lightTexels() + i;
}

// Whether a tent of at most MAX_SPLAT_RADIUS texels around `nearest` can reach a resolved texel.
bool mayReachResolved(ivec2 nearest) {
    ivec2 r = ivec2(MAX_SPLAT_RADIUS + 1);
    return all(greaterThanEqual(nearest + r, ivec2(push.resolved.xy))) && all(lessThan(nearest - r, ivec2(push.resolved.zw)));
}

#endif
