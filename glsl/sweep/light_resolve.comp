#version 460
#extension GL_GOOGLE_include_directive : require
// After light_splat.comp for plane j: the flux sums become the intensity and direction of plane j
// (I = flux / (d.f)), and are cleared for the next plane. Flux that lands inside an opaque
// object is absorbed there. No clamp is needed: a texel can hold at most the flux that enters
// the grid, so a focal point stays finite and keeps its energy.
#include "sweep.glsl"

void main() {
    bool run;
    ivec2 t = dispatchTexel(run);  // the swept texels of plane j
    if (!run) return;
    uint light = push.light, j = push.plane;
    float channels[LIGHT_FLUX_CHANNELS];
    for (uint c = 0u; c < LIGHT_FLUX_CHANNELS; ++c) {
        uint i = fluxIndex(light, c, t);
        channels[c] = lightFlux[i];
        lightFlux[i] = 0.0;
    }
    vec3 flux = vec3(channels[0], channels[1], channels[2]);
    vec3 dsum = vec3(channels[3], channels[4], channels[5]);

    vec3 lightDir = frame.lights[light].direction.xyz;
    vec3 d = length(dsum) > 1e-20 ? normalize(dsum) : lightDir;
    float cosD = dot(d, frame.forward.xyz);
    if (cosD <= 1e-3) d = lightDir;
    // The direction is stored with the length of the mean resultant (the lookups read it as the
    // light's coherence): below 1 where the texel's rays arrive from several directions.
    float lum = dot(flux, vec3(1.0 / 3.0));
    float coherence = lum > 0.0 && cosD > 1e-3 ? clamp(length(dsum) / lum, 0.0, 1.0) : 1.0;
    vec3 p = lightTexelPoint(t, j, light);
    int o = classify(p);
    int layer = lightLayer(light, j);
    // Inside an opaque object the light is not valid; nor is it outside the bounds, where every
    // object is cut off: a receiver clipped by the bounds (a floor a little thicker than nothing)
    // would otherwise see its own shadow beyond them as light of its lit side.
    if (isOpaque(o) || !inBounds(p)) {
        imageStore(lightIntensity, ivec3(t, layer), vec4(0.0));
        imageStore(lightDirection, ivec3(t, layer), vec4(d, 1.0));
        return;
    }
    vec3 intensity = flux / max(dot(d, frame.forward.xyz), 1e-3);
    imageStore(lightIntensity, ivec3(t, layer), vec4(intensity, 1.0));
    imageStore(lightDirection, ivec3(t, layer), vec4(d * coherence, texelMedium(o)));
}
