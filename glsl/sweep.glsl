// Shared by the sweep's compute shaders: bindings, the light-buffer lookups and the planes; the
// evaluation of the packed object trees, the media and the shading models come from scene.glsl.
// See docs/method.md.
#ifndef CAUSTICA_SWEEP_GLSL
#define CAUSTICA_SWEEP_GLSL

#include "scene.glsl"

layout(local_size_x = WORKGROUP_X, local_size_y = WORKGROUP_Y) in;

layout(set = 0, binding = BINDING_LIGHT_INTENSITY, rgba32f) uniform image2DArray lightIntensity;
layout(set = 0, binding = BINDING_LIGHT_DIRECTION, rgba32f) uniform image2DArray lightDirection;
layout(set = 0, binding = BINDING_VIEW_POSITION, rgba32f) uniform image2D viewPosition;
layout(set = 0, binding = BINDING_VIEW_DIRECTION, rgba32f) uniform image2D viewDirection;
layout(set = 0, binding = BINDING_VIEW_RADIANCE, rgba32f) uniform image2D viewRadiance;
layout(set = 0, binding = BINDING_VIEW_THROUGHPUT, rgba32f) uniform image2D viewThroughput;

layout(push_constant) uniform PushConstants { SweepPush push; };

// ---------------------------------------------------------------------------------------------
// Planes and the light grid.

float planeDepth(uint j) { return frame.sweep.x + float(j) * frame.sweep.y; }
float depthOf(vec3 p) { return dot(p - frame.eye.xyz, frame.forward.xyz); }

vec3 lightTexelPoint(ivec2 t, uint j) {
    vec2 c = frame.lightGrid.xy + vec2(t) * frame.lightGrid.zw;
    return frame.eye.xyz + c.x * frame.right.xyz + c.y * frame.up.xyz + planeDepth(j) * frame.forward.xyz;
}

// Continuous light-grid coordinates of p (texel centres at integers).
vec2 lightTexelCoord(vec3 p) {
    vec3 d = p - frame.eye.xyz;
    return (vec2(dot(d, frame.right.xyz), dot(d, frame.up.xyz)) - frame.lightGrid.xy) / frame.lightGrid.zw;
}

ivec2 lightGridSize() { return ivec2(frame.image.zw); }
int lightLayer(uint light, uint j) { return int(2u * light + (j & 1u)); }

struct LightSample {
    vec3 intensity;  // beam irradiance, on a surface perpendicular to the direction
    vec3 direction;
    float weight;    // how much of the footprint lies outside opaque objects
};

// Bilinear lookup that ignores texels inside opaque objects (their validity, alpha, is 0), so
// that light next to a receiver is not darkened by the receiver's inside. Outside the grid lies
// outside the bounds, where the light arrives unobstructed.
LightSample lookupLight(vec2 f, uint light, int layer) {
    vec2 b = floor(f);
    vec2 w = f - b;
    ivec2 base = ivec2(b);
    ivec2 size = lightGridSize();
    vec3 sumI = vec3(0.0), sumD = vec3(0.0);
    float sumW = 0.0;
    for (int k = 0; k < 4; ++k) {
        ivec2 o = ivec2(k & 1, k >> 1);
        ivec2 t = base + o;
        float bw = (o.x == 1 ? w.x : 1.0 - w.x) * (o.y == 1 ? w.y : 1.0 - w.y);
        vec4 I, D;
        if (any(lessThan(t, ivec2(0))) || any(greaterThanEqual(t, size))) {
            I = vec4(frame.lights[light].irradiance.rgb, 1.0);
            D = vec4(frame.lights[light].direction.xyz, 1.0);
        } else {
            I = imageLoad(lightIntensity, ivec3(t, layer));
            D = imageLoad(lightDirection, ivec3(t, layer));
        }
        float vw = bw * I.a;
        sumI += vw * I.rgb;
        sumD += vw * D.xyz;
        sumW += vw;
    }
    LightSample s;
    s.weight = sumW;
    if (sumW > 1e-6) {
        s.intensity = sumI / sumW;
        s.direction = length(sumD) > 0.0 ? normalize(sumD) : frame.lights[light].direction.xyz;
    } else {
        s.intensity = vec3(0.0);
        s.direction = frame.lights[light].direction.xyz;
    }
    return s;
}

// The light arriving at point p (between plane j-1 and plane j) from plane j-1: p is traced back
// along the local light direction onto plane j-1 and looked up there.
LightSample lightAt(vec3 p, uint light, uint j) {
    int layer = lightLayer(light, j - 1u);
    float back = depthOf(p) - planeDepth(j - 1u);
    LightSample s = lookupLight(lightTexelCoord(p), light, layer);
    for (int it = 0; it < 2; ++it) {
        float df = max(dot(s.direction, frame.forward.xyz), 1e-3);
        vec3 q = p - s.direction * (back / df);
        s = lookupLight(lightTexelCoord(q), light, layer);
    }
    return s;
}

#endif
