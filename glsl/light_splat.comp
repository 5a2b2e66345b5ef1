#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_atomic_float : require
// Light pass for plane j, forward (LIGHT_SPLAT): every texel of plane j-1 sends its flux along
// its direction to plane j, bent by the index gradient and attenuated on the way, and splats it
// bilinearly onto the texels there (light_resolve.comp turns the sums into intensity and
// direction). Splatting is the adjoint of bilinear lookup: the flux leaving a plane is the flux
// arriving at the next, whatever the rays do, so caustics keep their energy through focal points
// and folds, where a backward lookup sees only one of the paths that meet.
#include "sweep.glsl"

layout(std430, set = 0, binding = BINDING_LIGHT_FLUX) buffer LightFluxBuffer { float lightFlux[]; };

void splat(ivec2 t, uint light, float w, vec3 flux, vec3 d) {
    // Flux landing outside the swept texels of plane j has left the bounds (it was refracted
    // inside them): it never comes back and no receiver sees it.
    if (!inLightGrid(t) || !sweptTexel(t) || w <= 0.0) return;
    ivec2 size = lightGridSize();
    uint texels = uint(size.x * size.y);
    uint base = light * LIGHT_FLUX_CHANNELS * texels + uint(t.y * size.x + t.x);
    float lum = dot(flux, vec3(1.0 / 3.0));
    atomicAdd(lightFlux[base + 0u * texels], w * flux.r);
    atomicAdd(lightFlux[base + 1u * texels], w * flux.g);
    atomicAdd(lightFlux[base + 2u * texels], w * flux.b);
    atomicAdd(lightFlux[base + 3u * texels], w * lum * d.x);
    atomicAdd(lightFlux[base + 4u * texels], w * lum * d.y);
    atomicAdd(lightFlux[base + 5u * texels], w * lum * d.z);
}

void main() {
    bool run;
    ivec2 t = dispatchTexel(run);  // the texels of plane j-1 whose light can land on swept ones
    if (!run) return;
    uint light = push.light, j = push.plane;
    int prev = lightLayer(light, j - 1u);
    vec4 I = imageLoad(lightIntensity, ivec3(t, prev));
    if (I.a <= 0.0 || max(I.r, max(I.g, I.b)) <= 0.0) return;  // inside an opaque object, or dark
    vec3 d = imageLoad(lightDirection, ivec3(t, prev)).xyz;
    vec3 fwd = frame.forward.xyz;
    float cosIn = dot(d, fwd);
    if (cosIn <= 1e-3) return;

    vec3 a = lightTexelPoint(t, j - 1u, light);
    vec3 b = a + d * (frame.sweep.y / cosIn);
    // Flux per texel area through plane j-1: I (d.f).
    vec3 flux = I.rgb * cosIn * propagateThroughMedia(a, b, d);
    if (dot(d, fwd) <= 1e-3) return;  // turned back against the sweep: it cannot be followed

    vec2 f = lightTexelCoord(b, j, light);
    // Light that was not refracted lands on its own texel (the grid is sheared along the light):
    // snap float noise away, so that one texel takes the flux instead of four.
    vec2 nearest = round(f);
    if (all(lessThan(abs(f - nearest), vec2(1e-3)))) f = nearest;
    vec2 fb = floor(f);
    vec2 w = f - fb;
    ivec2 base = ivec2(fb);
    splat(base, light, (1.0 - w.x) * (1.0 - w.y), flux, d);
    splat(base + ivec2(1, 0), light, w.x * (1.0 - w.y), flux, d);
    splat(base + ivec2(0, 1), light, (1.0 - w.x) * w.y, flux, d);
    splat(base + ivec2(1, 1), light, w.x * w.y, flux, d);
}
