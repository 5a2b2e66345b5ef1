#version 460
#extension GL_GOOGLE_include_directive : require
// The view rays through the whole sweep, in one dispatch (paper steps 7-9): each ray starts at
// the eye's pixel centre on plane 0 and is stepped plane by plane from push.resolved.x to
// push.resolved.y, its state in registers. Outside every object it jumps to the plane where it
// enters the next object's box; inside boxes it probes every plane step, and each surface it
// crosses is one turn of the event loop: bisection, Fresnel, refraction or total internal
// reflection, as view_step.comp did on its plane. A view ray's path does not depend on the light,
// which only adds to its radiance: where a crossing needs the light of plane j-1 (a highlight on
// glass, a receiver that looks the light up) the ray leaves a record that view_answer.comp
// answers once that plane's light is resolved; receivers lit by deposits are shaded by
// view_finish.comp after the sweep. Media attenuate by Beer-Lambert (absorption + scattering),
// add their emission and, where they scatter, leave records of the light they scatter towards
// the eye (viewMediumPiece); radiance is composited front to back through the path's throughput.
#include "view.glsl"

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(px, ivec2(uvec2(frame.width, frame.height))))) return;
    vec2 ndc = (vec2(px) + 0.5) / vec2(uvec2(frame.width, frame.height)) * 2.0 - 1.0;
    float tanHalf = frame.tanHalfFov, aspect = frame.aspect;
    vec3 d = normalize(frame.forward.xyz + ndc.x * tanHalf * aspect * frame.right.xyz - ndc.y * tanHalf * frame.up.xyz);
    // On plane 0, or at the eye when plane 0 lies behind it (the camera is inside the bounds).
    vec3 x = frame.eye.xyz + d * (max(planeDepth(0u), 0.0) / dot(d, frame.forward.xyz));
    int medium = classify(x);
    uint records = 0u;
    if (isOpaque(medium)) {  // the first plane starts inside an opaque object: nothing is seen
        imageStore(viewPosition, px, vec4(x, float(VIEW_DONE)));
        imageStore(viewDirection, px, vec4(d, float(medium + 1)));
        imageStore(viewRadiance, px, vec4(0.0, 0.0, 0.0, 1.0));
        imageStore(viewThroughput, px, vec4(vec3(0.0), 1.0));
        endRecords(px, records);
        return;
    }

    vec3 radiance = vec3(0.0), throughput = vec3(1.0);
    float widening = 1.0;  // the beam's widening by refractions so far (footprintRoughness)
    vec3 fwd = frame.forward.xyz, env = frame.environment.rgb;
    bool done = false, atReceiver = false, offSweep = false;
    int bisections = int(frame.bisectionSteps);
    int surfaceAtReceiver = 0;
    uint j = push.resolved.x, lastPlane = push.resolved.y;
    int crossed = 0;  // surfaces crossed on the way to plane j so far

    // The event loop: each turn advances the ray plane by plane (the inner loop, kept small: on
    // CPU drivers every branch of a loop body runs for every lane) to its next surface, then
    // crosses that surface.
    while (!done) {
        vec3 a, b;
        int objectY = medium;
        bool found = false;
        while (j <= lastPlane) {
            float df = dot(d, fwd);
            if (df <= 1e-4) {  // it cannot reach the next plane: it leaves the sweep sideways or back
                offSweep = true;
                break;
            }
            // Crossings solved for: the next one is found on the whole rest of the ray at once,
            // and its plane is the one it lies in front of.
            if (solvedCrossings() && !(HAS_TRANSFER && isGraded(medium))) {
                float tEnd = (planeDepth(lastPlane) - depthOf(x)) / df;
                if (tEnd <= 0.0) {
                    j = lastPlane + 1u;
                    break;
                }
                objectY = sceneHasMeshes() ? probeOwner(x, d, tEnd, medium, 0, true, a, b) : solvedOwner(x, d, tEnd, medium, a, b);
                if (objectY == medium) {
                    radiance += viewMediumPiece(records, x, d, tEnd, medium, throughput, push.resolved.x, lastPlane);
                    throughput *= exp(-opticalDepth(medium, x, x + d * tEnd));
                    x += d * tEnd;
                    j = lastPlane + 1u;
                    break;
                }
                float plane = ceil((depthOf(0.5 * (a + b)) - frame.firstPlaneDepth) / frame.planeSpacing);
                j = uint(clamp(plane, float(j), float(lastPlane)));
                found = true;
                break;
            }
            // Empty-space skipping: outside every object no surface lies before the next box, so
            // the ray goes straight to the last plane in front of it (or, meeting none, sees the
            // environment, as view_finish.comp would give it after the last plane).
            if (SKIP_EMPTY_PIXELS && medium < 0 && crossed == 0) {
                float tEnter;
                if (!nextBoxEntry(x, d, tEnter)) {
                    radiance += throughput * env;
                    done = true;
                    break;
                }
                float front = floor((depthOf(x + d * tEnter) - frame.firstPlaneDepth) / frame.planeSpacing);
                if (front >= float(j)) {
                    uint p = uint(min(front, float(lastPlane)));
                    x += d * ((planeDepth(p) - depthOf(x)) / df);
                    j = p + 1u;
                    continue;
                }
            }
            float t = (planeDepth(j) - depthOf(x)) / df;
            // Inside a graded index the ray bends: it marches to the plane (or its next surface).
            if (HAS_TRANSFER && t > 0.0 && crossed < kMaxCrossings && isGraded(medium)) {
                objectY = marchGraded(x, d, medium, planeDepth(j), throughput, a, b);
                if (objectY != medium) {
                    found = true;
                    break;
                }
                if (dot(d, fwd) <= 1e-4) continue;  // turned: it leaves the sweep (above)
                t = 0.0;
            }
            if (t > 0.0) {
                objectY = crossed == kMaxCrossings ? medium : probeOwner(x, d, t, medium, kViewProbes, false, a, b);
                if (objectY != medium) {
                    found = true;
                    break;
                }
                radiance += viewMediumPiece(records, x, d, t, medium, throughput, push.resolved.x, lastPlane);
                throughput *= exp(-opticalDepth(medium, x, x + d * t));
                x += d * t;
            }
            ++j;
            crossed = 0;
        }
        if (!found) break;

        // The crossing: located by bisection between the probes either side of it.
        ++crossed;
        ViewCrossing c = locateCrossing(x, d, medium, objectY, bisections, a, b);
        radiance += viewMediumPiece(records, x, d, length(c.hit - x), medium, throughput, push.resolved.x, lastPlane);
        throughput *= c.absorbed;
        int objectB = c.objectB, surface = c.surface;
        vec3 hit = c.hit, nOut = c.nOut, n = c.n;
        vec3 v = -d;

        if (isMetal(objectB)) {  // a mirror: the ray goes on reflected, as refracted rays do
            throughput *= metalReflectance(metalOf(objectB), dot(n, v));
            d = reflect(d, n);
            x = a;
            continue;
        }
        if (isOpaque(objectB)) {  // a receiver: shade and stop
            GpuMaterial m = receiverMaterial(objectB);
            radiance += throughput * materialEnvAlbedo(m, dot(n, v)) * env;  // a constant environment, integrated over the BRDF
            // The lights that deposit on it are added by view_finish.comp; the others are looked
            // up on plane j-1 (a record).
            bool deferred = false, looked = false;
            for (uint l = 0u; l < lightCount(); ++l) {
                if (lightDeposits(l) && receiverSlot(objectB) >= 0) deferred = true;
                else looked = true;
            }
            // (A record's answer takes the albedo of the object's material: a mesh's base colour
            // goes into its weight.)
            if (looked)
                leaveRecord(records, j, a, n, medium, v, RECORD_RECEIVER,
                            isMeshObject(objectB) ? throughput * meshHitSurface.albedo : throughput, objectB);
            if (deferred) {
                x = a;
                medium = objectB;
                surfaceAtReceiver = surface;
                atReceiver = true;
            } else {
                throughput = vec3(0.0);
            }
            done = true;
            break;
        }

        float n1 = iorOf(medium), n2 = iorOf(objectB);
        float fr = fresnelDielectric(dot(n, v), n1, n2);
        // At total internal reflection the ray itself carries the reflection on (and will see the
        // environment where it leaves): adding the environment here as well would count it once
        // per bounce.
        if (fr < 1.0) radiance += throughput * fr * env;
        if (lightCount() > 0u) {
            float alpha = footprintRoughness(materialRoughness(materialOf(surface)), surface, hit, nOut, widening, dot(n, v));
            leaveRecord(records, j, a, n, medium, v, alpha, throughput, objectB);
        }
        leaveInterface(c, fr, n1, n2, a, b, x, d, medium, throughput, widening);
    }
    // A ray that can no longer reach the next plane is finished off the sweep (rare: once, here).
    if (offSweep) {
        radiance += throughput * finishOffSweep(x, d, medium, env, bisections);
        done = true;
    }

    // At a receiver some lights deposit on (VIEW_RECEIVER): its point, the ray's direction, the
    // receiver + 1, the path's throughput and the object whose surface it is.
    imageStore(viewPosition, px, vec4(x, float(atReceiver ? VIEW_RECEIVER : done ? VIEW_DONE : VIEW_ALIVE)));
    imageStore(viewDirection, px, vec4(d, float(medium + 1)));
    imageStore(viewRadiance, px, vec4(radiance, 1.0));
    imageStore(viewThroughput, px, vec4(throughput, atReceiver ? float(surfaceAtReceiver) : widening));
    endRecords(px, records);
}
