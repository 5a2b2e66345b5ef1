#version 460
#extension GL_GOOGLE_include_directive : require
// View rays from the eye through each pixel centre, placed on plane 0.
#include "sweep.glsl"

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(px, ivec2(uvec2(frame.width, frame.height))))) return;
    vec2 ndc = (vec2(px) + 0.5) / vec2(uvec2(frame.width, frame.height)) * 2.0 - 1.0;
    float tanHalf = frame.tanHalfFov, aspect = frame.aspect;
    vec3 d = normalize(frame.forward.xyz + ndc.x * tanHalf * aspect * frame.right.xyz - ndc.y * tanHalf * frame.up.xyz);
    // On plane 0, or at the eye when plane 0 lies behind it (the camera is inside the bounds).
    vec3 x = frame.eye.xyz + d * (max(planeDepth(0u), 0.0) / dot(d, frame.forward.xyz));
    int o = classify(x);
    bool blocked = isOpaque(o);  // the first plane starts inside an opaque object: nothing is seen
    // Empty-space skipping: a ray outside every object that meets no object's box sees only the
    // environment, as view_finish.comp would give it after the last plane.
    bool empty = SKIP_EMPTY_PIXELS && !blocked && o < 0 && !rayMeetsObjects(x, d);
    imageStore(viewPosition, px, vec4(x, float(blocked || empty ? VIEW_DONE : VIEW_ALIVE)));
    imageStore(viewDirection, px, vec4(d, float(o + 1)));
    imageStore(viewRadiance, px, vec4(empty ? frame.environment.rgb : vec3(0.0), blocked ? 1.0 : 0.0));
    imageStore(viewThroughput, px, vec4(blocked ? vec3(0.0) : vec3(1.0), 1.0));  // w: the beam's widening
}
