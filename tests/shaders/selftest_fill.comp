#version 460
#extension GL_GOOGLE_include_directive : require
// Plumbing self-test of the engine (tests/test_vulkan.cpp): writes a known pattern into the view
// radiance image, one layer of the light intensity array and the shapes buffer, using the same
// descriptor layout and push constants as the sweep.
#include "caustica_shared.h"

layout(local_size_x = WORKGROUP_X, local_size_y = WORKGROUP_Y) in;

layout(constant_id = 0) const float SCALE = 1.0;
layout(constant_id = 1) const uint OFFSET = 0u;

layout(std430, set = 0, binding = BINDING_SHAPES) writeonly buffer Values { vec4 values[]; };
layout(set = 0, binding = BINDING_LIGHT_INTENSITY, rgba32f) uniform writeonly image2DArray layers;
layout(set = 0, binding = BINDING_VIEW_RADIANCE, rgba32f) uniform writeonly image2D target;

layout(push_constant) uniform PushConstants { SweepPush push; };

void main() {
    ivec2 p = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = imageSize(target);
    if (any(greaterThanEqual(p, size))) return;
    // Pixel (x, y) with y = 0 the top row: (x, y, plane, light) * SCALE + OFFSET.
    vec4 v = vec4(p.x, p.y, push.plane, push.light) * SCALE + float(OFFSET);
    imageStore(target, p, v);
    imageStore(layers, ivec3(p, int(push.light)), v + 1000.0);
    values[p.y * size.x + p.x] = v + 0.5;
}
