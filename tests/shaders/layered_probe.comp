#version 460
#extension GL_GOOGLE_include_directive : require
// Evaluates the layered receivers (caustica_shading.h) for a buffer of inputs, as the passes that
// include scene.glsl see them, so that tests/test_layered.cpp can compare them with their C++
// forms. Binds two of the sweep layout's storage buffers:
//
//   input  (BINDING_LIGHT_RAYS), 4 vec4 per sample:
//     (n.xyz, coat), (v.xyz, subsurface), (l.xyz, roughness), (albedo.rgb, 0)
//   output (BINDING_VIEW_RECORDS), 2 vec4 per sample:
//     (receiverLayeredBrdfCos(...), 0), (receiverDirectionalAlbedo(albedo, roughness, coat, subsurface, n.v), 0)
#define CAUSTICA_SCENE_UBO  // binding 0 is the layout's uniform buffer (unused here)
#include "scene.glsl"

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = BINDING_LIGHT_RAYS) readonly buffer ProbeInput { vec4 probeIn[]; };
layout(std430, set = 0, binding = BINDING_VIEW_RECORDS) writeonly buffer ProbeOutput { vec4 probeOut[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(probeOut.length()) / 2u) return;
    vec4 a = probeIn[4u * i], b = probeIn[4u * i + 1u], c = probeIn[4u * i + 2u], albedo = probeIn[4u * i + 3u];
    bool subsurface = b.w > 0.5;
    probeOut[2u * i] = vec4(receiverLayeredBrdfCos(albedo.rgb, 1.0, c.w, a.w, subsurface, a.xyz, b.xyz, c.xyz), 0.0);
    probeOut[2u * i + 1u] = vec4(receiverDirectionalAlbedo(albedo.rgb, c.w, a.w, subsurface, dot(a.xyz, b.xyz)), 0.0);
}
