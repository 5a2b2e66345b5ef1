#version 460
#extension GL_GOOGLE_include_directive : require
// Evaluates the shading models for a buffer of inputs, as every pass that includes scene.glsl
// sees them, so that tests/test_shading.cpp can compare them with their C++ forms
// (caustica_shading.h in double precision). Binds two of the sweep layout's storage buffers:
//
//   input  (BINDING_LIGHT_RAYS), SHADING_PROBE_INPUT_VEC4S per sample:
//     (n.xyz, cosI), (v.xyz, etaI), (l.xyz, etaT), (albedo.rgb, s), (alpha, t, r, 0)
//   output (BINDING_VIEW_RECORDS), SHADING_PROBE_OUTPUT_VEC4S per sample:
//     (fresnelDielectric(cosI, etaI, etaT), cookTorrance(n, v, l, alpha, etaI, etaT),
//      ggx(t, alpha), schlickZ(t, r)), (receiverBrdfCos(albedo, s, n, v, l), smithG1(t, alpha))
//
// One invocation per sample; the output buffer's length says how many there are.
#define CAUSTICA_SCENE_UBO  // binding 0 is the layout's uniform buffer (unused here)
#include "scene.glsl"

#define SHADING_PROBE_INPUT_VEC4S 5
#define SHADING_PROBE_OUTPUT_VEC4S 2

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = BINDING_LIGHT_RAYS) readonly buffer ProbeInput { vec4 probeIn[]; };
layout(std430, set = 0, binding = BINDING_VIEW_RECORDS) writeonly buffer ProbeOutput { vec4 probeOut[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(probeOut.length()) / SHADING_PROBE_OUTPUT_VEC4S) return;
    uint at = i * SHADING_PROBE_INPUT_VEC4S;
    vec4 a = probeIn[at], b = probeIn[at + 1], c = probeIn[at + 2], albedo = probeIn[at + 3], e = probeIn[at + 4];
    vec3 n = a.xyz, v = b.xyz, l = c.xyz;
    float cosI = a.w, etaI = b.w, etaT = c.w, s = albedo.w, alpha = e.x, t = e.y, r = e.z;
    uint to = i * SHADING_PROBE_OUTPUT_VEC4S;
    probeOut[to] = vec4(fresnelDielectric(cosI, etaI, etaT), cookTorrance(n, v, l, alpha, etaI, etaT), ggx(t, alpha),
                        schlickZ(t, r));
    probeOut[to + 1] = vec4(receiverBrdfCos(albedo.rgb, s, n, v, l), smithG1(t, alpha));
}
