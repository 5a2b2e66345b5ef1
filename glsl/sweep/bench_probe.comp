#version 460
#extension GL_GOOGLE_include_directive : require
// The device's floor for the sweep (`caustica bench --probe`): per pixel and plane only what the
// method cannot do without, the field of one object (value and analytic gradient) at the ray's
// point on the plane and a refraction update of its direction, all planes (push.resolved.x to
// .y) in one dispatch. The sweep's time per pixel-plane against this one says how far it is from
// what the device can do.
#include "sweep.glsl"

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(px, ivec2(uvec2(frame.width, frame.height))))) return;
    vec2 ndc = (vec2(px) + 0.5) / vec2(uvec2(frame.width, frame.height)) * 2.0 - 1.0;
    float tanHalf = frame.tanHalfFov, aspect = frame.aspect;
    vec3 d = normalize(frame.forward.xyz + ndc.x * tanHalf * aspect * frame.right.xyz - ndc.y * tanHalf * frame.up.xyz);
    vec3 x = frame.eye.xyz;
    uint object = push.light;  // the object evaluated
    float sum = 0.0;
    for (uint j = push.resolved.x; j <= push.resolved.y; ++j) {
        x += d * ((planeDepth(j) - depthOf(x)) / max(dot(d, frame.forward.xyz), 1e-3));
        vec4 f = objectEval(object, x);
        d = normalize(d + 1e-3 * f.xyz);  // bent by the gradient
        sum += f.w;
    }
    imageStore(viewRadiance, px, vec4(d, sum));
}
