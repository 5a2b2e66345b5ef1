#version 460
#extension GL_GOOGLE_include_directive : require
// Evaluates the transfer functions and marches rays through a graded index (scene.glsl's
// absorptionAt, iorAt, gradedStep) on a packed scene, as every pass that includes scene.glsl
// sees them, so that tests/test_transfer.cpp can compare them with their C++ forms and with the
// ray equation's exact solutions. Binds the reference layout's scene buffers (0-5, the transfer
// table) and two of its storage buffers:
//
//   input  (BINDING_REF_CAMERA), 2 vec4 per sample: (x.xyz, mode), (d.xyz, stop)
//   output (BINDING_REF_SPLAT), 2 vec4 per sample:
//     mode 0: (absorptionAt(0, x), iorAt(0, x).w), (scatteringAt(0, x), emissionAt(0, x).x)
//     mode 1: the ray from x along d marched through object 0 until y falls to `stop`:
//             (the point where it crosses y = stop, steps), (its direction there, 0)
#include "reference_shared.h"
#include "scene.glsl"

layout(local_size_x = 64) in;

layout(std430, set = 0, binding = BINDING_REF_CAMERA) readonly buffer ProbeInput { vec4 probeIn[]; };
layout(std430, set = 0, binding = BINDING_REF_SPLAT) writeonly buffer ProbeOutput { vec4 probeOut[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(probeOut.length()) / 2u) return;
    vec4 a = probeIn[2u * i], b = probeIn[2u * i + 1u];
    vec3 x = a.xyz, d = normalize(b.xyz);
    if (a.w < 0.5) {
        probeOut[2u * i] = vec4(absorptionAt(0, x), iorAt(0, x).w);
        probeOut[2u * i + 1u] = vec4(scatteringAt(0, x), emissionAt(0, x).x);
        return;
    }
    float stop = b.w;
    int steps = 0;
    for (; steps < 100000 && x.y > stop; ++steps) {
        vec3 chord, dEnd = d;
        float h = gradedStep(0, x, dEnd, 1e30, chord);
        vec3 y = x + chord * h;
        if (y.y <= stop) {
            x += chord * ((x.y - stop) / max(x.y - y.y, 1e-30) * h);
            d = dEnd;
            break;
        }
        x = y;
        d = dEnd;
    }
    probeOut[2u * i] = vec4(x, float(steps));
    probeOut[2u * i + 1u] = vec4(d, 0.0);
}
