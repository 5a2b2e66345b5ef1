#version 460
#extension GL_GOOGLE_include_directive : require
// The first plane of one light's sweep (push.plane: 0, or the last plane in front of every
// object's box when empty planes are skipped): the light as it enters the bounds, unchanged by
// the empty planes before it (none inside opaque objects). Both layers of the ping-pong pair are
// written: texels that later planes do not sweep (outside the bounds) keep this light. With the
// forward transport each texel also starts its light ray here, on its own texel, in both planes
// of the pair (a ray that is never refracted is never written again).
#include "sweep.glsl"

void main() {
    bool run;
    ivec2 t = dispatchTexel(run);
    if (!run) return;
    uint light = push.light;
    vec3 p = lightTexelPoint(t, push.plane, light);
    int o = classify(p);
    float valid = isOpaque(o) ? 0.0 : 1.0;
    for (uint k = 0u; k < 2u; ++k) {
        int layer = lightLayer(light, push.plane + k);
        imageStore(lightIntensity, ivec3(t, layer), vec4(valid * frame.lights[light].irradiance.rgb, valid));
        imageStore(lightDirection, ivec3(t, layer), vec4(frame.lights[light].direction.xyz, texelMedium(o)));
        if (frame.transport == float(LIGHT_SPLAT)) {
            LightRay r;
            r.pos = vec2(t);
            r.dir = frame.lights[light].direction.xyz;
            r.flux = valid * frame.lights[light].irradiance.rgb * dot(r.dir, frame.forward.xyz);
            storeLightRay(t, light, push.plane + k, r);
        }
    }
}
