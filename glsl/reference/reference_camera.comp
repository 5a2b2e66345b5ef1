#version 460
#extension GL_GOOGLE_include_directive : require
// Reference camera pass: one path per pixel and pass, from the eye through a uniformly jittered
// point of the pixel. Receivers: next-event estimation to every directional light through an
// unoccluded shadow ray (a shadow ray that meets any object is blocked: light that reaches a
// receiver through glass is the light pass's), then the BRDF is sampled, which is also how the
// constant environment is found. Dielectric interfaces: the lights' Cook-Torrance highlight (as
// the sweep shades it), then Fresnel-weighted choice of reflection or refraction (Snell; total
// internal reflection), radiance scaled by (n1/n2)^2 on refraction. Media absorb by
// Beer-Lambert; participating media (scattering or emitting) are flown through by delta tracking
// (deltaTrack), gathering their emission, and a path scattered in them does next-event estimation
// to every light by the phase function, then samples Henyey-Greenstein for its new direction.
// Shadow rays pass boundaries that do not change the index (smoke, ior 1 media), attenuated by
// each medium's extinction. The radiance is added to the pixel's sum; the pixel owns its sum, so
// no atomics.
// Where the path needs light that came through glass (its first receiver reached through glass or
// inside a medium, the first interfaces it meets from inside a medium), it leaves a visible point
// in the hash grid for this pass's photons (reference_light.comp).
#include "reference.glsl"

// Records visible point `slot` of `pixel` and links it into its grid cell.
void addVisiblePoint(uint pixel, uint slot, int object, vec3 p, vec3 n, vec3 v, vec3 beta, float etaSide,
                     float etaBeyond) {
    uint point = ref.visibleSlots * pixel + slot;
    visible[point] = VisiblePoint(p, float(object + 1), n, etaSide, v, etaBeyond, vec4(beta, 0.0));
    uint previous = atomicExchange(grid[gridHash(gridCell(p))], point + 1u);
    grid[ref.gridMask + 1u + point] = previous;
}

// Every ray of a path, the shadow rays included, is traced by the one call of traceEvent below:
// lavapipe compiles a shader with one inlined root search many times faster than one with three.
void main() {
    uint item = gl_GlobalInvocationID.x;
    if (item >= push.count) return;
    uint pixel = push.offset + item;
    uint width = frame.width, height = frame.height;
    if (pixel >= width * height) return;
    rngInit(pixel, 0u);
    uint px = pixel % width, py = pixel / width;

    vec2 jitter = vec2(rand(), rand());
    vec2 ndc = (vec2(px, py) + jitter) / vec2(width, height) * 2.0 - 1.0;
    float tanHalf = frame.tanHalfFov, aspect = frame.aspect;
    vec3 d = normalize(frame.forward.xyz + ndc.x * tanHalf * aspect * frame.right.xyz - ndc.y * tanHalf * frame.up.xyz);
    vec3 x = frame.eye.xyz;
    int medium = eyeMedium();
    vec3 env = frame.environment.rgb;
    vec3 radiance = vec3(0.0);
    vec3 beta = vec3(1.0);
    float offset = surfaceOffset();
    uint flags = ref.flags;
    bool lightNee = (flags & (REF_FLAG_LIGHT_TRACE_DIRECT | REF_FLAG_NO_LIGHT_NEE)) == 0u;
    uint lights = frame.lightCount;

    bool entering = false;
    bool alive = true;
    if (isOpaque(medium)) {
        alive = false;  // the eye is inside an opaque object: it sees nothing
    } else if (!enterBounds(x, d, entering)) {
        radiance = env;
        alive = false;
    }

    // Next-event estimation pending at the last vertex: light neeLight.. of the vertex at
    // neeOrigin (in neeMedium), with its normal, view direction, throughput and material; at a
    // scattering vertex in a medium (neeScatter) the phase function in place of the BRDF. The
    // shadow ray under way: from shadowX in shadowMedium, carrying `carried` towards the light.
    uint neeLight = lights;
    vec3 neeOrigin = vec3(0.0), neeN = vec3(0.0), neeV = vec3(0.0), neeBeta = vec3(0.0);
    bool neeReceiver = true, neeScatter = false, shadowOn = false;
    int neeMedium = -1, shadowMedium = -1;
    vec3 shadowX = vec3(0.0), toLight = vec3(0.0), carried = vec3(0.0);
    GpuMaterial neeMaterial;
    float neeN1 = 1.0, neeN2 = 1.0;
    int depth = 0;
    // Whether the path met a dielectric interface before its first receiver. Without density
    // estimation such pixels lack the caustics seen through glass (class (c) of
    // docs/reference.md), which the coverage reports; with it, only the inner faces beyond the
    // slots for them (whose highlight of light from inside is not estimated) leave it incomplete.
    bool beforeFirstReceiver = true, specularBefore = false;
    uint innerFaces = 0u;  // visible points left at interfaces met from inside
    bool density = densityEstimation();
    float behindSpecular = 0.0;

    for (int step = 0; step < 4096; ++step) {
        // The next shadow ray with something to carry, if any (or the one under way).
        bool shadow = shadowOn;
        for (; !shadow && neeLight < lights; ++neeLight) {
            toLight = -frame.lights[neeLight].direction.xyz;
            if (!neeScatter && dot(neeN, toLight) <= 0.0) continue;
            vec3 f = neeScatter    ? vec3(henyeyGreenstein(dot(-toLight, neeV), phaseOf(neeMedium)))
                     : neeReceiver ? materialBrdfCos(neeMaterial, neeN, neeV, toLight)
                                   : vec3(cookTorrance(neeN, neeV, toLight, neeMaterial.roughness, neeN1, neeN2));
            carried = neeBeta * frame.lights[neeLight].irradiance.rgb * f;
            if (any(greaterThan(carried, vec3(0.0)))) {
                shadow = true;
                shadowX = neeOrigin;
                shadowMedium = neeMedium;
                break;
            }
        }
        if (!shadow && !alive) break;

        // Inside a graded index the ray marches (gradedStep): each step's straight piece is traced
        // alone, and the ray bends between them.
        bool graded = !shadow && !entering && HAS_TRANSFER && isGraded(medium);
        vec3 dEnd = d;
        float reach = INF;
        if (graded) {
            vec3 chord;
            reach = gradedStep(medium, x, dEnd, INF, chord);
            d = chord;
        }
        Event e = traceEvent(shadow ? shadowX : x, shadow ? toLight : d, shadow ? shadowMedium : medium, reach,
                             !shadow && entering);
        if (shadow) {
            // A boundary that keeps the index (a medium of ior 1 in air, smoke) lets the light
            // through, attenuated by the medium's extinction; any other object blocks it.
            shadowOn = e.hit && !isOpaque(e.owner) && iorOf(e.owner) == iorOf(shadowMedium);
            if (shadowOn) {
                carried *= shadowTransmittance(shadowMedium, shadowX, toLight, e.t);
                shadowX += toLight * e.tAfter - e.normal * offset;
                shadowMedium = e.owner;
                continue;
            }
            if (!e.hit) radiance += carried;
            ++neeLight;
            continue;
        }
        entering = false;
        if (graded && !e.hit) {  // the step stays in the medium
            beta *= exp(-opticalDepth(medium, x, x + d * reach));
            x += d * reach;
            d = dEnd;
            continue;
        }
        if (!e.hit) {
            radiance += beta * env;
            break;
        }
        if (trackedMedium(medium)) {
            float tc;
            int flight = deltaTrack(x, d, medium, e.t, beta, radiance, tc);
            if (flight == FLIGHT_ABSORBED) break;
            if (flight == FLIGHT_SCATTERED) {
                vec3 p = x + d * tc;
                if (lightNee) {
                    neeLight = 0u;
                    neeScatter = true;
                    neeOrigin = p;
                    neeMedium = medium;
                    neeV = -d;
                    neeBeta = beta;
                }
                d = henyeyGreensteinSample(d, phaseOf(medium), rand(), rand());
                x = p;
                ++depth;
                if (depth >= int(ref.maxDepth) || !any(greaterThan(beta, vec3(0.0))) || !survive(beta, depth)) alive = false;
                continue;
            }
        } else {
            beta *= exp(-opticalDepth(medium, x, x + d * e.t));
        }
        vec3 n = e.normal;
        vec3 v = -d;
        vec3 before = x + d * e.tBefore, after = x + d * e.tAfter;

        if (isMetal(e.owner)) {  // a mirror: reflected, its light beyond comes as through glass
            if (beforeFirstReceiver) specularBefore = true;
            beta *= metalReflectance(metalOf(e.owner), dot(n, v));
            d = reflect(d, n);
            x = before + n * offset;
        } else if (isOpaque(e.owner)) {
            GpuMaterial m = receiverMaterial(e.owner);
            vec3 origin = before + n * offset;
            // (A visible point's photons take the albedo of the object's material: a mesh's base
            // colour goes into its throughput.)
            vec3 seen = isMeshObject(e.owner) ? beta * meshHitSurface.albedo : beta;
            if (beforeFirstReceiver && (specularBefore || medium >= 0)) {
                // Light reaches it through glass only (inside a medium there is no next-event
                // estimation): the photons bring it.
                if (density) addVisiblePoint(pixel, REF_VISIBLE_RECEIVER, e.owner, before, n, v, seen, 0.0, 0.0);
                else behindSpecular = 1.0;
            }
            beforeFirstReceiver = false;
            if (lightNee && medium < 0) {
                neeLight = 0u;
                neeReceiver = true;
                neeScatter = false;
                neeMedium = -1;
                neeMaterial = m;
                neeOrigin = origin;
                neeN = n;
                neeV = v;
                neeBeta = beta;
            }
            vec3 l;
            beta *= sampleReceiver(m, n, v, l);
            d = l;
            x = origin;
        } else {
            int surface = interfaceObject(medium, e.owner);
            float n1 = iorOf(medium), n2 = iorOf(e.owner);
            if (lightNee && medium < 0 && n1 != n2) {  // the lights' highlight, as the sweep shades it
                neeLight = 0u;
                neeReceiver = false;
                neeScatter = false;
                neeMedium = -1;
                neeMaterial = materialAt(materialOf(surface));
                neeN1 = n1;
                neeN2 = n2;
                neeOrigin = before + n * offset;
                neeN = n;
                neeV = v;
                neeBeta = beta;
            }
            // (A boundary that keeps the index, a medium's of ior 1, bends no light: shadow rays
            // pass it.)
            if (beforeFirstReceiver && n1 != n2) specularBefore = true;
            // The lights' highlight on an interface seen from inside a medium (light that came in
            // through glass): by the photons at the first such faces (as many as there are slots).
            if (beforeFirstReceiver && medium >= 0 && lights > 0u && n1 != n2) {
                if (density && REF_VISIBLE_INTERFACE + innerFaces < ref.visibleSlots)
                    addVisiblePoint(pixel, REF_VISIBLE_INTERFACE + innerFaces++, surface, before, n, v, beta, n1, n2);
                else
                    behindSpecular = 1.0;
            }
            float fr = fresnelDielectric(dot(n, v), n1, n2);
            if (rand() < fr) {
                d = reflect(d, n);
                x = before + n * offset;
            } else {
                d = refract(d, n, n1 / n2);
                beta *= (n1 / n2) * (n1 / n2);  // radiance / n^2 is what a ray carries unchanged
                x = after - n * offset;
                medium = e.owner;
            }
        }
        ++depth;
        if (depth >= int(ref.maxDepth) || !any(greaterThan(beta, vec3(0.0))) || !survive(beta, depth)) alive = false;
    }

    cameraSum[2u * pixel] += vec4(radiance, 1.0);
    cameraSum[2u * pixel + 1u] += vec4(behindSpecular, 0.0, 0.0, 0.0);
}
