#version 460
#extension GL_GOOGLE_include_directive : require
// View pass for plane j (paper steps 7-9): each ray steps to plane j. Where it crosses a surface
// on the way (a change of the owning object), the crossing is located by bisection and shaded
// with the analytic normal: receivers are lit from the light buffer of plane j-1 and end the ray;
// at dielectric interfaces the environment and the lights' highlights are reflected with Fresnel's
// weight and the ray refracts by Snell's law (or reflects at total internal reflection). Media
// absorb by Beer-Lambert. Radiance is composited front to back through the path's throughput.
#include "sweep.glsl"

const int kMaxCrossings = 4;  // surfaces one ray may cross between two planes

// The fraction of light l that reaches p straight, outside the sweep: 0 behind an opaque object,
// Beer-Lambert through media (their refraction is not followed).
vec3 straightLight(vec3 p, uint l, float h) {
    vec3 toLight = -frame.lights[l].direction.xyz;
    vec3 tr = vec3(1.0);
    for (int k = 1; k < 512; ++k) {
        vec3 q = p + toLight * (h * float(k));
        if (!inBounds(q)) return tr;
        int o = classify(q);
        if (isOpaque(o)) return vec3(0.0);
        tr *= exp(-absorptionOf(o) * h);
    }
    return tr;
}

// A view ray that can no longer reach the next plane (totally reflected inside glass, it turns
// back toward the camera or runs along the planes) leaves the sweep: its light buffers are gone.
// It is finished by marching it through the scene: refraction and Fresnel at interfaces as in the
// sweep, and at the receiver it meets, the environment and the lights as they arrive straight
// (shadowed by opaque objects, absorbed by media, not refracted); after four more total
// reflections it takes the environment. Returns the radiance it adds, before the path's
// throughput. Paths reflected several times inside glass are chaotic: the smallest change of
// where they start moves where they end.
vec3 finishOffSweep(vec3 x, vec3 d, int medium, vec3 env, int bisections) {
    float h = length(frame.boundsMax.xyz - frame.boundsMin.xyz) / 256.0;
    vec3 sum = vec3(0.0), beta = vec3(1.0);
    int reflections = 0;
    for (int k = 0; k < 1024; ++k) {
        vec3 y = x + d * h;
        if (!inBounds(y)) return sum + beta * env * envInMedium(medium);
        int objectY = classify(y);
        if (objectY == medium) {
            beta *= exp(-absorptionOf(medium) * h);
            x = y;
            continue;
        }
        vec3 a = x, b = y;
        int objectB = bisectOwner(a, b, medium, objectY, bisections);
        vec3 hit = 0.5 * (a + b);
        beta *= exp(-absorptionOf(medium) * length(hit - x));
        int surface = interfaceObject(medium, objectB);
        vec3 nOut = outwardNormal(surface, hit);
        vec3 n = dot(nOut, d) < 0.0 ? nOut : -nOut;
        if (isOpaque(objectB)) {
            GpuMaterial m = materials[materialOf(objectB)];
            vec3 lit = m.albedo.rgb * env;
            for (uint l = 0u; l < lightCount(); ++l)
                lit += frame.lights[l].irradiance.rgb * straightLight(a + n * (0.5 * h), l, h) *
                       receiverBrdfCos(m.albedo.rgb, m.albedo.w, n, -d, -frame.lights[l].direction.xyz);
            return sum + beta * lit;
        }
        float n1 = iorOf(medium), n2 = iorOf(objectB);
        float fr = fresnelDielectric(dot(n, -d), n1, n2);
        if (fr >= 1.0) {
            if (++reflections > 4) return sum + beta * env * envInMedium(medium);
            d = reflect(d, n);
            x = a;
        } else {
            sum += beta * fr * env;
            beta *= (1.0 - fr) * radianceRatio(n1, n2);
            d = refract(d, n, n1 / n2);
            x = b;
            medium = objectB;
        }
    }
    return sum + beta * env * envInMedium(medium);
}

// The roughness that a surface's highlight shows over one pixel: the lobe's alpha widened by how
// much the normal turns across the pixel's footprint on the surface (geometric specular
// antialiasing, after Tokuyoshi and Kaplanyan 2019). A pixel shows the mean of the highlight
// over its footprint; a lobe sharper than the normal's turn across a pixel, evaluated at the
// pixel's centre alone, would put the lobe's whole peak into the one pixel that meets it (a
// sharp light on a smooth ball seen from afar). With normal differences dn_u, dn_v across the
// pixel, a lobe that falls inside it shows its mean over the pixel's normals, 1 / (|dn_u| |dn_v|)
// (the lobe integrates to 1 over the normals); GGX's peak 1 / (pi alpha^2) equals it when
// alpha^2 = (|dn_u|^2 + |dn_v|^2) / (2 pi). That is added to the lobe's alpha^2, kept below 0.18
// (where one pixel covers a whole curved surface). The footprint is the pixel's width at the
// hit's distance from the eye, times the beam's widening by the refractions on the way
// (`widening`) and by the surface's obliquity (1 / cos), both taken as the geometric mean over
// the two axes (one widens, the other does not).
float footprintRoughness(float alpha, int surface, vec3 hit, vec3 nOut, float widening, float cosV) {
    float pixel = 2.0 * frame.eye.w / float(frame.image.y) * length(hit - frame.eye.xyz) *
                  sqrt(widening / max(cosV, 1e-2));
    vec3 u = normalize(cross(nOut, abs(nOut.x) < 0.9 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0)));
    vec3 v = cross(nOut, u);
    vec3 du = outwardNormal(surface, hit + u * pixel) - nOut, dv = outwardNormal(surface, hit + v * pixel) - nOut;
    float added = min((dot(du, du) + dot(dv, dv)) / (2.0 * PI), 0.18);
    return sqrt(alpha * alpha + added);
}

// How a refraction from cosI to cosT (of the angles with the normal) widens a beam across the
// plane of incidence: width cosT / cosI after it. Kept within [1/16, 16].
float refractionWidening(float cosI, float cosT) { return clamp(cosT / max(cosI, 1e-3), 1.0 / 16.0, 16.0); }

void main() {
    ivec2 px = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(px, ivec2(frame.image.xy)))) return;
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
    int bisections = int(frame.shading.z);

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
        int objectY = probeOwner(x, d, t, medium, kViewProbes, a, b);
        if (objectY == medium || crossing == kMaxCrossings) {
            throughput *= exp(-absorptionOf(medium) * t);
            x += d * t;
            break;
        }
        // Locate the first change of owner between the probes either side of it.
        int objectB = bisectOwner(a, b, medium, objectY, bisections);
        vec3 hit = 0.5 * (a + b);
        throughput *= exp(-absorptionOf(medium) * length(hit - x));
        int surface = interfaceObject(medium, objectB);
        vec3 nOut = outwardNormal(surface, hit);
        vec3 n = dot(nOut, d) < 0.0 ? nOut : -nOut;  // facing the ray
        vec3 v = -d;

        if (isOpaque(objectB)) {  // a receiver: shade and stop
            GpuMaterial m = materials[materialOf(objectB)];
            vec3 lit = m.albedo.rgb * env;  // a constant environment, integrated over the BRDF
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
                lit += s.intensity * receiverBrdfCos(m.albedo.rgb, m.albedo.w, n, v, -s.direction);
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
        float alpha = footprintRoughness(materials[materialOf(surface)].surface.x, surface, hit, nOut, widening, dot(n, v));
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
        if (fr >= 1.0) {  // total internal reflection: stays in the medium
            d = reflect(d, n);
            x = a;
        } else {
            throughput *= (1.0 - fr) * radianceRatio(n1, n2);
            vec3 dIn = d;
            d = refract(d, n, n1 / n2);
            widening *= refractionWidening(dot(n, -dIn), dot(-n, d));
            x = b;
            medium = objectB;
        }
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
