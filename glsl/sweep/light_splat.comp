#version 460
#extension GL_GOOGLE_include_directive : require
// Light pass for plane j, forward (LIGHT_SPLAT): every light ray moves from plane j-1 to plane j
// along its own direction, bent by the index gradient and attenuated on the way, and splats its
// flux onto the texels around where it lands, over a footprint as wide as the spacing of its
// neighbouring rays (light_resolve.comp turns the sums into intensity and direction).
// Splatting is the adjoint of lookup: the flux leaving a plane is the flux arriving at the next,
// so caustics keep their energy through focal points and folds. Because each ray keeps its own
// direction, rays that meet at a focus part again behind it, and beams that cross pass through
// each other. A ray that meets a receiver deposits its flux where it met it (see
// depositedLight in sweep.glsl), and ends.
#include "light.glsl"

// The spacing on plane j of the rays next to ray t along `axis`: the shorter of the two one-sided
// differences, so that at the rim of a lens (one neighbour refracted, the other not) the ray's
// footprint follows the side it belongs with. Without a live neighbour: one texel.
vec2 neighbourSpacing(ivec2 t, ivec2 axis, vec2 here, uint light, uint j) {
    vec2 best = vec2(axis);
    float bestLen = 3.0e38;
    for (int s = -1; s <= 1; s += 2) {
        ivec2 n = t + s * axis;
        if (!inLightGrid(n)) continue;
        LightRay r = loadLightRay(n, light, j - 1u);
        if (!lightRayAlive(r)) continue;
        vec2 e = float(s) * (straightOn(r, light) - here);
        float len = dot(e, e);
        if (len < bestLen) {
            bestLen = len;
            best = e;
        }
    }
    return best;
}


// The queue this pipeline steps (light_classify.comp): LIGHT_QUEUE_RECEIVER leaves out the code
// of media, LIGHT_QUEUE_STRAIGHT that of receivers too.
layout(constant_id = SPEC_LIGHT_QUEUE) const uint QUEUE = LIGHT_QUEUE_MEDIA;

void main() {
    uint light = push.light, j = push.plane;
    uint i = gl_WorkGroupID.x * LIGHT_QUEUE_GROUP + gl_LocalInvocationIndex;
    if (i >= lightQueue[queueSlot(light, j, QUEUE)]) return;
    uint texel = lightQueue[queueEntry(light, QUEUE, i)];
    ivec2 t = ivec2(texel % uint(lightGridSize().x), texel / uint(lightGridSize().x));
    LightRay ray = loadLightRay(t, light, j - 1u);
    vec3 lightDir = frame.lights[light].direction.xyz;
    bool straight = ray.pos == vec2(t) && ray.dir == lightDir;
    // Unrefracted (or dead) light outside the bounds: unchanged in both planes of the pair.
    if (straight && !inTexelRect(t, push.sources)) return;
    LightRay dead = ray;
    dead.flux = vec3(0.0);
    if (!lightRayAlive(ray)) {
        storeLightRay(t, light, j, dead);
        return;
    }

    vec3 fwd = frame.forward.xyz;
    vec3 d = ray.dir;
    float cosIn = dot(d, fwd);
    vec3 a = lightGridPoint(ray.pos, j - 1u, light);
    float step = frame.planeSpacing / max(cosIn, 1e-3);
    vec3 b = a + d * step;
    vec3 flux = ray.flux;
    vec4 receiverHit = vec4(0.0, 0.0, 0.0, -1.0);  // where the ray meets a receiver (w: the object; -1 none)
    vec3 hitFlux = flux;
    bool media = QUEUE == LIGHT_QUEUE_MEDIA, objects = QUEUE != LIGHT_QUEUE_STRAIGHT;
    if (media && cosIn > 1e-3 && nearTransparent(a, b, 1e-4 * frame.planeSpacing)) {
        b = a;
        LightTrace trace = traceLightToPlane(b, d, planeDepth(j));
        flux *= trace.transmittance;
        book(light, LIGHT_LEDGER_REFLECTED, ray.flux * trace.reflected);
        receiverHit = trace.receiverHit;
        hitFlux = ray.flux * trace.receiverTransmittance;
    } else if (objects && cosIn > 1e-3 &&
               ((lightDeposits(light) && nearReceiver(a, b, 1e-4 * frame.planeSpacing)) ||
                (sceneHasMeshes() && nearObject(a, b, 1e-4 * frame.planeSpacing)))) {
        // Straight through empty space: the first receiver on the way, if any (outside every
        // transparent object, the ray is outside every object). Meshes stop the light whether
        // or not it deposits: they have no inside to end it in.
        vec3 pa, pb;
        int o = probeOwner(a, d, step, -1, kLightProbes, lightSolvesCrossings(), pa, pb);
        if (o >= 0) {
            o = bisectOwner(pa, pb, -1, o, int(frame.bisectionSteps));
            receiverHit = vec4(0.5 * (pa + pb), float(o));
        }
    }
    // The ray's footprint on plane j, from where its neighbours land going straight on (their
    // bend on this plane is left out: it is small against their spacing). Converging rays splat
    // bilinearly (half-width one texel); diverging ones spread over the gap between them.
    vec2 here = straightOn(ray, light);
    vec2 eu = neighbourSpacing(t, ivec2(1, 0), here, light, j);
    vec2 ev = neighbourSpacing(t, ivec2(0, 1), here, light, j);
    vec2 h = clamp(abs(eu) + abs(ev), vec2(1.0), vec2(float(MAX_SPLAT_RADIUS)));

    // Where it meets a receiver with a slot, the ray deposits its flux there, by the column of
    // the hit, over the same footprint: view_finish.comp shades the receiver from the deposits.
    // It ends there.
    int slot = lightDeposits(light) ? receiverSlot(int(receiverHit.w)) : -1;
    if (slot >= 0)
        splatTent(receiverFluxBase(light, uint(slot)), false, snapToTexel(lightColumnCoord(receiverHit.xyz, light)), h,
                  hitFlux, d);
    bool absorbed = receiverHit.w >= 0.0;

    vec2 f = snapToTexel(lightTexelCoord(b, j, light));
    ivec2 nearest = ivec2(round(f));
    // Turned back against the sweep (it cannot be followed) or left the bounds (it never comes
    // back: a refracted ray outside them or outside the swept texels, which cover them): the ray
    // ends, whichever texels are swept, so that it takes no part in its neighbours' footprints
    // either. Light that goes straight on, on its own texel, is left alone outside the bounds: its
    // column may enter them on a later plane (texels near a transparent object's box are
    // dispatched before the bounds reach them). One that meets a receiver, or lands inside an
    // opaque object, still splats onto plane j, where light_resolve.comp absorbs what lands on
    // texels inside it, and ends there.
    bool turnedBack = cosIn <= 1e-3 || dot(d, fwd) <= 1e-3;
    bool unbent = straight && d == ray.dir;
    if (turnedBack || !inLightGrid(nearest) || (!unbent && (!sweptTexel(nearest) || !inBounds(b)))) {
        if (turnedBack) book(light, LIGHT_LEDGER_TURNED_BACK, flux);
        storeLightRay(t, light, j, dead);
        return;
    }
    LightRay next;
    next.pos = f;
    next.dir = d;
    next.flux = flux;
    storeLightRay(t, light, j, absorbed || (objects && isOpaque(classify(b))) ? dead : next);
    // Past a mesh nothing of it arrives on plane j (past a functional receiver it lands inside
    // it, where the resolve absorbs it).
    if (!isMeshObject(int(receiverHit.w))) splatTent(planeFluxBase(light), true, f, h, flux, d);
}
