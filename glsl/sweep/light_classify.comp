#version 460
#extension GL_GOOGLE_include_directive : require
// Light pass for plane j, forward (LIGHT_SPLAT), first part: every stepped light ray (push.texels,
// by the texel it started on) is looked at cheaply and either left alone (unrefracted light that
// stays on its texel and whose splat nothing reads), moved here (light going straight through
// empty space that lands where no light is resolved: it only changes position), or queued for
// light_splat.comp: LIGHT_QUEUE_MEDIA where the step comes near a transparent object (or turns
// back), LIGHT_QUEUE_RECEIVER where it comes near another object (a receiver to deposit on),
// LIGHT_QUEUE_STRAIGHT where it goes straight through empty space but its splat lands near
// resolved texels. Each queue's indirect dispatch grows by a workgroup per
// LIGHT_QUEUE_GROUP rays.
#include "light.glsl"

void enqueue(ivec2 t, uint light, uint j, uint queue) {
    uint slot = queueSlot(light, j, queue);
    uint i = atomicAdd(lightQueue[slot], 1u);
    lightQueue[queueEntry(light, queue, i)] = uint(t.y * lightGridSize().x + t.x);
    if (i % LIGHT_QUEUE_GROUP == 0u) atomicAdd(lightQueueDispatch[3u * slot], 1u);
}

void main() {
    bool run;
    ivec2 t = dispatchTexel(run);
    if (!run) return;
    uint light = push.light, j = push.plane;
    LightRay ray = loadLightRay(t, light, j - 1u);
    bool straight = ray.pos == vec2(t) && ray.dir == frame.lights[light].direction.xyz;
    // Unrefracted (or dead) light outside the bounds: unchanged in both planes of the pair.
    if (straight && !inTexelRect(t, push.sources)) return;
    if (!lightRayAlive(ray)) {
        LightRay dead = ray;
        dead.flux = vec3(0.0);
        storeLightRay(t, light, j, dead);
        return;
    }
    vec3 d = ray.dir;
    float cosIn = dot(d, frame.forward.xyz);
    vec3 a = lightGridPoint(ray.pos, j - 1u, light);
    vec3 b = a + d * (frame.planeSpacing / max(cosIn, 1e-3));
    if (cosIn <= 1e-3 || nearTransparent(a, b, 1e-4 * frame.planeSpacing)) {
        enqueue(t, light, j, LIGHT_QUEUE_MEDIA);
        return;
    }
    if (nearObject(a, b, 1e-4 * frame.planeSpacing)) {
        enqueue(t, light, j, LIGHT_QUEUE_RECEIVER);
        return;
    }
    // Through empty space: it goes straight on to b.
    vec2 f = snapToTexel(lightTexelCoord(b, j, light));
    ivec2 nearest = ivec2(round(f));
    if (mayReachResolved(nearest)) {
        enqueue(t, light, j, LIGHT_QUEUE_STRAIGHT);
        return;
    }
    if (straight) return;  // still on its texel, as both planes of the pair hold it
    // Refracted before: it moves, or ends where it left the swept texels or the bounds (it never
    // comes back), as light_splat.comp would end it.
    LightRay next = ray;
    if (!inLightGrid(nearest) || !sweptTexel(nearest) || !inBounds(b)) next.flux = vec3(0.0);
    else next.pos = f;
    storeLightRay(t, light, j, next);
}
