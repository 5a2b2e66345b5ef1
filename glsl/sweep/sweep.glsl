// Shared by the sweep's compute shaders: the bindings, push constants and specialization
// constants of the sweep, then its parts in order: the boxes and planes (planes.glsl), the light
// grid and its lookups (light_grid.glsl), the deposits on receivers (deposits.glsl), the crossings
// of surfaces (crossings.glsl) and the light through media (media.glsl). The evaluation of the
// packed object trees, the media and the shading models come from scene.glsl. See docs/method.md.
#ifndef CAUSTICA_SWEEP_GLSL
#define CAUSTICA_SWEEP_GLSL

#define CAUSTICA_SCENE_UBO  // the sweep binds the scene's uniform buffers too
#include "scene.glsl"
#define CROSSING_PERTURBATIONS SWEEP_SOLVED_PERTURBATIONS
#include "crossing.glsl"

layout(local_size_x = WORKGROUP_X, local_size_y = WORKGROUP_Y) in;

layout(set = 0, binding = BINDING_LIGHT_INTENSITY, rgba32f) uniform image2DArray lightIntensity;
layout(set = 0, binding = BINDING_LIGHT_DIRECTION, rgba32f) uniform image2DArray lightDirection;
layout(set = 0, binding = BINDING_VIEW_POSITION, rgba32f) uniform image2D viewPosition;
layout(set = 0, binding = BINDING_VIEW_DIRECTION, rgba32f) uniform image2D viewDirection;
layout(set = 0, binding = BINDING_VIEW_RADIANCE, rgba32f) uniform image2D viewRadiance;
layout(set = 0, binding = BINDING_VIEW_THROUGHPUT, rgba32f) uniform image2D viewThroughput;

layout(push_constant) uniform PushConstants { SweepPush push; };

// Specialization constants of the sweep (ids in caustica_shared.h; the scene's are in scene.glsl).
layout(constant_id = SPEC_LIGHT_COUNT) const uint LIGHT_COUNT = 0xFFFFFFFFu;
layout(constant_id = SPEC_SKIP_EMPTY_PIXELS) const bool SKIP_EMPTY_PIXELS = false;

uint lightCount() { return LIGHT_COUNT == 0xFFFFFFFFu ? frame.lightCount : LIGHT_COUNT; }

#include "planes.glsl"
#include "light_grid.glsl"
#include "deposits.glsl"
#include "crossings.glsl"
#include "media.glsl"

#endif
