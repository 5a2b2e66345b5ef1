#version 460
#extension GL_GOOGLE_include_directive : require
// View pass for plane j (paper steps 7-9): each ray steps to plane j. Where it crosses a surface
// on the way (a change of the owning object), the crossing is located by bisection and shaded
// with the analytic normal: receivers are lit from the light buffer of plane j-1 and end the ray;
// at dielectric interfaces the environment and the lights' highlights are reflected with Fresnel's
// weight and the ray refracts by Snell's law (or reflects at total internal reflection). Media
// absorb by Beer-Lambert. Radiance is composited front to back through the path's throughput.
#include "view.glsl"

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(px, ivec2(uvec2(frame.width, frame.height))))) return;
    vec4 position = imageLoad(viewPosition, px);
    if (position.w != float(VIEW_ALIVE)) return;
    vec4 direction = imageLoad(viewDirection, px);
    vec4 radiance = imageLoad(viewRadiance, px);
    vec4 throughputW = imageLoad(viewThroughput, px);
    vec3 throughput = throughputW.rgb;
    float widening = throughputW.w;  // the beam's widening by refractions so far (footprintRoughness)

    vec3 x = position.xyz, d = direction.xyz;
    int medium = int(direction.w) - 1;
    uint j = push.plane;
    vec3 fwd = frame.forward.xyz, env = frame.environment.rgb;
    float zj = planeDepth(j);
    bool done = false, atReceiver = false;
    int bisections = int(frame.bisectionSteps);

    for (int crossing = 0; crossing <= kMaxCrossings && !done; ++crossing) {
        float df = dot(d, fwd);
        if (df <= 1e-4) {  // it cannot reach the next plane: it leaves the sweep sideways or back
            radiance.rgb += throughput * finishOffSweep(x, d, medium, env, bisections);
            done = true;
            break;
        }
        float t = (zj - depthOf(x)) / df;
        if (t <= 0.0) break;
        vec3 a, b;
        int objectY = probeOwner(x, d, t, medium, kViewProbes, solvedCrossings(), a, b);
        if (objectY == medium || crossing == kMaxCrossings) {
            throughput *= exp(-opticalDepth(medium, x, x + d * t));
            x += d * t;
            break;
        }
        // Locate the first change of owner between the probes either side of it.
        ViewCrossing c = locateCrossing(x, d, medium, objectY, bisections, a, b);
        throughput *= c.absorbed;
        int objectB = c.objectB, surface = c.surface;
        vec3 hit = c.hit, nOut = c.nOut, n = c.n;
        vec3 v = -d;

        if (isMetal(objectB)) {  // a mirror: the ray goes on reflected
            throughput *= metalReflectance(metalOf(objectB), dot(n, v));
            d = reflect(d, n);
            x = a;
            continue;
        }
        if (isOpaque(objectB)) {  // a receiver: shade and stop
            GpuMaterial m = receiverMaterial(objectB);
            vec3 lit = materialEnvAlbedo(m, dot(n, v)) * env;  // a constant environment, integrated over the BRDF
            // The lights that deposit their flux on it are added by view_finish.comp, once every
            // light ray has met the receiver: the light that meets the surface between planes
            // j-1 and j need not be the light of plane j-1 around it (a focus just in front of
            // the receiver, light leaving water onto the floor). The others are looked up.
            bool deferred = false;
            for (uint l = 0u; l < lightCount(); ++l) {
                if (lightDeposits(l) && receiverSlot(objectB) >= 0) {
                    deferred = true;
                    continue;
                }
                LightSample s = lightAt(a, l, j, medium);
                lit += s.intensity * materialBrdfCos(m, n, v, -s.direction);
            }
            radiance.rgb += throughput * lit;
            radiance.a = 1.0;
            if (deferred) {
                x = a;
                medium = objectB;
                widening = float(surface);
                atReceiver = true;
            } else {
                throughput = vec3(0.0);
            }
            done = true;
            break;
        }

        float n1 = iorOf(medium), n2 = iorOf(objectB);
        float fr = fresnelDielectric(dot(n, v), n1, n2);
        float alpha = footprintRoughness(materialRoughness(materialOf(surface)), surface, hit, nOut, widening, dot(n, v));
        // At total internal reflection the ray itself carries the reflection on (and will see the
        // environment where it leaves): adding the environment here as well would count it once
        // per bounce, and a ray caught between parallel faces would gather it without bound.
        vec3 reflected = fr < 1.0 ? fr * env : vec3(0.0);
        for (uint l = 0u; l < lightCount(); ++l) {
            LightSample s = lightAt(a, l, j, medium);
            // Light arriving from a spread of directions s (near a focus) widens the highlight
            // to the half vector's spread s/2 where that is wider than the lobe, with
            // s^2 = 2 (1 - coherence): the energy stays, the peak that one mean direction would
            // put into one pixel spreads. Narrower spreads leave the lobe as it is.
            float spread = max(alpha, sqrt(0.5 * (1.0 - s.coherence)));
            reflected += s.intensity * cookTorrance(n, v, -s.direction, spread, n1, n2);
        }
        radiance.rgb += throughput * reflected;
        leaveInterface(c, fr, n1, n2, a, b, x, d, medium, throughput, widening);
    }

    // Empty-space skipping: a ray turned by a surface, back outside every object, that meets no
    // object's box any more sees only the environment (as view_finish.comp would add it).
    if (SKIP_EMPTY_PIXELS && !done && medium < 0 && d != direction.xyz && !rayMeetsObjects(x, d)) {
        radiance.rgb += throughput * env;
        done = true;
    }
    // At a receiver some lights deposit on (VIEW_RECEIVER): its point, the ray's direction, the
    // receiver + 1, the path's throughput and the object whose surface it is.
    imageStore(viewPosition, px, vec4(x, float(atReceiver ? VIEW_RECEIVER : done ? VIEW_DONE : VIEW_ALIVE)));
    imageStore(viewDirection, px, vec4(d, float(medium + 1)));
    imageStore(viewRadiance, px, radiance);
    imageStore(viewThroughput, px, vec4(throughput, widening));
}
