#version 460
#extension GL_GOOGLE_include_directive : require
// The first plane of one light's sweep (push.plane: 0, or the last plane in front of every
// object's box when empty planes are skipped): the light as it enters the bounds, unchanged by
// the empty planes before it (none inside opaque objects).
#include "sweep.glsl"

void main() {
    ivec2 t = ivec2(gl_GlobalInvocationID.xy);
    if (!inLightGrid(t)) return;
    uint light = push.light;
    vec3 p = lightTexelPoint(t, push.plane, light);
    int o = classify(p);
    float valid = isOpaque(o) ? 0.0 : 1.0;
    int layer = lightLayer(light, push.plane);
    imageStore(lightIntensity, ivec3(t, layer), vec4(valid * frame.lights[light].irradiance.rgb, valid));
    imageStore(lightDirection, ivec3(t, layer), vec4(frame.lights[light].direction.xyz, iorOf(o)));
}
