#version 460
#extension GL_GOOGLE_include_directive : require
// After the last plane: rays still travelling see the environment (as it is seen from the medium
// they are in).
#include "sweep.glsl"

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(px, ivec2(frame.image.xy)))) return;
    vec4 radiance = imageLoad(viewRadiance, px);
    if (imageLoad(viewPosition, px).w == float(VIEW_ALIVE)) {
        int medium = int(imageLoad(viewDirection, px).w) - 1;  // a ray may leave the bounds inside a medium
        radiance.rgb += imageLoad(viewThroughput, px).rgb * frame.environment.rgb * envInMedium(medium);
    }
    imageStore(viewRadiance, px, vec4(radiance.rgb, 1.0));
}
