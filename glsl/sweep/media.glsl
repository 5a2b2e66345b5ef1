// Part of sweep.glsl: light through the media: bending by the smoothed index field and
// absorption over one step of the light pass (propagateThroughMedia), and a light ray traced to
// the next plane across sharp interfaces, refracted and reflected (traceLightToPlane).
#ifndef CAUSTICA_SWEEP_MEDIA_GLSL
#define CAUSTICA_SWEEP_MEDIA_GLSL

// Bends direction d over one step of the light pass through the smoothed index field and
// returns the Beer-Lambert and Fresnel transmittance of the straight segment a -> b. In a
// participating medium the light loses its extinction, absorption + scattering: the light
// scattered out of the beam is what the view rays gather back by in-scattering.
// The optical direction v = n d is advanced by the integrated index gradient and renormalised
// so that |v| = n at the end of the step: the component of n d across the gradient is kept
// exactly, which is Snell's law for a planar interface; where no real direction keeps it, the
// ray is reflected (total internal reflection).
vec3 bend(vec3 d, float nStart, vec3 kick, float nEnd) {
    float kl = length(kick);
    if (kl < 1e-12) return d;
    vec3 g = kick / kl;
    float dn = dot(d, g);
    vec3 dt = nStart * (d - dn * g) / nEnd;  // the tangential part of n d is unchanged by the kick
    float dt2 = dot(dt, dt);
    if (dt2 >= 1.0) return d - 2.0 * dn * g;
    return dt + (dn >= 0.0 ? 1.0 : -1.0) * sqrt(1.0 - dt2) * g;
}

// What a step through the media lets through (per channel) and the fraction of the light entering
// it that was reflected at an interface on the way (and so left the light sweep).
struct Propagation {
    vec3 transmittance;
    vec3 reflected;
};

Propagation propagateThroughMedia(vec3 a, vec3 b, inout vec3 d) {
    vec3 transmittance = vec3(1.0);
    vec3 reflected = vec3(0.0);
    float width = frame.indexSmoothing;
    if (!nearTransparent(a, b, width)) return Propagation(transmittance, reflected);
    vec3 seg = b - a;
    float len = length(seg);
    vec3 d0 = d;
    vec4 n0 = indexField(a, width), n1 = indexField(a + 0.5 * seg, width), n2 = indexField(b, width);
    bool bends = HAS_REFRACTION && (n0.w != n1.w || n1.w != n2.w ||
                 dot(n0.xyz, n0.xyz) + dot(n1.xyz, n1.xyz) + dot(n2.xyz, n2.xyz) > 0.0);
    vec3 tau = vec3(0.0);
    int oa = classify(a), ob = classify(b);
    // Extinction that varies with F' is sampled along the segment as the bending is.
    bool varies = transferOf(oa) != 0u || transferOf(ob) != 0u;
    if (bends || varies) {
        const int steps = 8;
        float h = len / float(steps);
        vec3 kick = vec3(0.0);  // integral of grad n along the segment
        for (int k = 0; k < steps; ++k) {
            vec3 x = a + seg * ((float(k) + 0.5) / float(steps));
            if (bends) kick += indexField(x, width).xyz * h;
            tau += extinctionAt(classify(x), x) * h;
        }
        if (bends) d = bend(d, n0.w, kick, n2.w);
    }
    if (!bends && !varies && (HAS_ABSORPTION || HAS_SCATTERING)) {  // without extinction tau stays 0
        vec3 sa = absorptionOf(oa) + scatteringOf(oa), sb = absorptionOf(ob) + scatteringOf(ob);
        if (oa == ob || sa == sb) {  // one extinction all along (into a receiver, say): nothing to locate
            tau = sa * len;
        } else {  // a sharp step of absorption: locate it, so that stiff media follow exp(-sigma d)
            float lo = 0.0, hi = 1.0;
            for (int k = 0; k < 10; ++k) {
                float m = 0.5 * (lo + hi);
                if (classify(a + m * seg) == oa) lo = m;
                else hi = m;
            }
            float split = 0.5 * (lo + hi);
            tau = sa * (split * len) + sb * ((1.0 - split) * len);
        }
    }
    transmittance *= exp(-tau);
    // Fresnel transmission where the segment crosses into another medium (light reflected there
    // leaves the light sweep; at total internal reflection the bent direction carries it all).
    if (oa != ob && !isOpaque(oa) && !isOpaque(ob)) {
        vec3 nrm = outwardNormal(interfaceObject(oa, ob), b);
        float r = fresnelDielectric(abs(dot(nrm, d0)), iorOf(oa), iorOf(ob));
        if (r < 1.0) {
            reflected = transmittance * r;
            transmittance *= 1.0 - r;
        }
    }
    return Propagation(transmittance, reflected);
}

// A ray (view or light) inside graded medium `medium` (isGraded) marched to the plane at depth zj by
// gradedStep, absorbing on the way. Stops at the first step whose straight piece leaves the
// medium: then x is that step's start, d its chord and a, b the probes either side of the
// crossing, and it returns the owner past it; `medium` where the ray reached the plane (or can no
// longer reach it: then dot(d, forward) <= 1e-4).
int marchGraded(inout vec3 x, inout vec3 d, int medium, float zj, inout vec3 transmittance, out vec3 a, out vec3 b) {
    vec3 fwd = frame.forward.xyz;
    float eps = 1e-6 * length(frame.boundsMax.xyz - frame.boundsMin.xyz);
    for (int k = 0; k < 4096; ++k) {
        float df = dot(d, fwd);
        if (df <= 1e-4) return medium;
        float t = (zj - depthOf(x)) / df;
        if (t <= eps) return medium;
        vec3 dEnd = d, chord;
        float h = gradedStep(medium, x, dEnd, t, chord);
        int objectY = probeOwner(x, chord, h, medium, 1, false, a, b);
        if (objectY != medium) {
            d = chord;
            return objectY;
        }
        transmittance *= exp(-extinctionAt(medium, x + chord * (0.5 * h)) * h);
        x += chord * h;
        d = dEnd;
    }
    return medium;
}

const int kLightCrossings = 4;  // surfaces one light ray may cross between two planes

// Moves a light ray from x (between the planes) to the plane at depth zj through the media,
// refracting it by Snell's law at every sharp change of index on the way (the exact integral of
// the ray equation across a step of n), reflecting it at total internal reflection, attenuating
// by Beer-Lambert per medium (absorption + scattering) and transmitting 1 - R (Fresnel) at each crossing; the reflected parts
// are summed in LightTrace.reflected. Each straight piece is probed (probeOwner) and a crossing
// located by bisection. Returns the transmittance; x ends on the plane, or where the ray turned
// back against the sweep (then dot(d, forward) <= 1e-3). A metal mirror reflects it (its
// reflectance multiplies the transmittance). A ray that meets a receiver goes on to the plane
// inside it (LightTrace.receiverHit says where it met it).
struct LightTrace {
    vec3 transmittance;
    vec3 reflected;  // the fraction of the light reflected at the crossings on the way
    // Where the ray met a receiver (xyz; w the receiver object, -1: none), and the
    // transmittance up to there.
    vec4 receiverHit;
    vec3 receiverTransmittance;
};

LightTrace traceLightToPlane(inout vec3 x, inout vec3 d, float zj) {
    LightTrace r;
    r.transmittance = vec3(1.0);
    r.reflected = vec3(0.0);
    r.receiverHit = vec4(0.0, 0.0, 0.0, -1.0);
    r.receiverTransmittance = vec3(0.0);
    vec3 fwd = frame.forward.xyz;
    int medium = lightSolvesCrossings() ? classify(x + d * crossingEps()) : classify(x);
    int bisections = int(frame.bisectionSteps);
    for (int crossing = 0; crossing <= kLightCrossings; ++crossing) {
        float df = dot(d, fwd);
        if (df <= 1e-3) return r;  // turned back: the caller books it
        float t = (zj - depthOf(x)) / df;
        if (t <= 0.0) return r;
        vec3 a, b;
        int objectB;
        bool reaches = false;  // the plane, in this medium
        if (HAS_TRANSFER && crossing < kLightCrossings && isGraded(medium)) {
            // Inside a graded index the ray bends: it marches to the plane or its next surface.
            objectB = marchGraded(x, d, medium, zj, r.transmittance, a, b);
            if (objectB == medium) return r;  // on the plane, or turned back (the caller books it)
            t = max((zj - depthOf(x)) / max(dot(d, fwd), 1e-3), 0.0);
        } else {
            objectB = probeOwner(x, d, t, medium, kLightProbes, lightSolvesCrossings(), a, b);
            reaches = objectB == medium || crossing == kLightCrossings;
        }
        vec3 hit = x + d * t;
        if (!reaches) {
            objectB = bisectOwner(a, b, medium, objectB, bisections);
            hit = 0.5 * (a + b);
        }
        // (One absorption for both ends: CPU drivers inline every call, and compile each copy.)
        r.transmittance *= exp(-opticalDepth(medium, x, hit));
        if (reaches) {
            x = hit;
            return r;
        }
        if (isMetal(objectB)) {  // a mirror: reflected on, with its share of the light
            vec3 nOut = outwardNormal(objectB, hit);
            vec3 n = dot(nOut, d) < 0.0 ? nOut : -nOut;
            r.transmittance *= metalReflectance(metalOf(objectB), dot(n, -d));
            d = reflect(d, n);
            x = a;
            continue;
        }
        if (isOpaque(objectB)) {  // into a receiver: on to the plane, where the resolve absorbs it
            r.receiverHit = vec4(hit, float(objectB));
            r.receiverTransmittance = r.transmittance;
            x += d * t;
            return r;
        }
        float n1 = iorOf(medium), n2 = iorOf(objectB);
        vec3 nOut = outwardNormal(interfaceObject(medium, objectB), hit);
        vec3 n = dot(nOut, d) < 0.0 ? nOut : -nOut;  // facing the ray
        float fr = fresnelDielectric(dot(n, -d), n1, n2);
        if (fr >= 1.0) {  // total internal reflection: the ray stays in the medium
            d = reflect(d, n);
            x = a;
        } else {
            r.reflected += r.transmittance * fr;
            r.transmittance *= 1.0 - fr;
            if (n1 != n2) d = refract(d, n, n1 / n2);
            x = b;
            medium = objectB;
        }
    }
    return r;
}

#endif
