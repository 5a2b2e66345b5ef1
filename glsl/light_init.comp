#version 460
#extension GL_GOOGLE_include_directive : require
// Plane 0 of one light's sweep: the light as it enters the bounds (none inside opaque objects).
#include "sweep.glsl"

void main() {
    ivec2 t = ivec2(gl_GlobalInvocationID.xy);
    if (!inLightGrid(t)) return;
    uint light = push.light;
    vec3 p = lightTexelPoint(t, 0u, light);
    int o = classify(p);
    float valid = isOpaque(o) ? 0.0 : 1.0;
    int layer = lightLayer(light, 0u);
    imageStore(lightIntensity, ivec3(t, layer), vec4(valid * frame.lights[light].irradiance.rgb, valid));
    imageStore(lightDirection, ivec3(t, layer), vec4(frame.lights[light].direction.xyz, iorOf(o)));
}
