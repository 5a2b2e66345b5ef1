#version 460
#extension GL_GOOGLE_include_directive : require
// Light pass for plane j (paper steps 3-6): back-trace to plane j-1, filtered lookup,
// Beer-Lambert attenuation, bending by the index gradient (ray equation), Fresnel transmission
// at a crossed interface, and the caustic gain from the Jacobian of the back-trace map.
#include "sweep.glsl"

const ivec2 kNeighbours[5] = ivec2[5](ivec2(0, 0), ivec2(-1, 0), ivec2(1, 0), ivec2(0, -1), ivec2(0, 1));

// Light looked up at continuous texel coordinate f, filtered with a 3x3 tent of taps spaced
// width/2 texels apart (width 0: one bilinear lookup).
LightSample filteredLight(vec2 f, uint light, int layer, float width) {
    if (width <= 0.0) return lookupLight(f, light, layer);
    vec3 sumI = vec3(0.0), sumD = vec3(0.0);
    float sumW = 0.0, sumTap = 0.0;
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            float tap = (dx == 0 ? 2.0 : 1.0) * (dy == 0 ? 2.0 : 1.0);
            LightSample s = lookupLight(f + 0.5 * width * vec2(dx, dy), light, layer);
            float w = tap * s.weight;
            sumI += w * s.intensity;
            sumD += w * s.direction;
            sumW += w;
            sumTap += tap;
        }
    }
    LightSample r;
    r.weight = sumW / sumTap;
    r.intensity = sumW > 1e-6 ? sumI / sumW : vec3(0.0);
    r.direction = length(sumD) > 0.0 ? normalize(sumD) : frame.lights[light].direction.xyz;
    return r;
}

// The optical direction v = n d advanced by the integrated index gradient, renormalised so that
// |v| = n at the end of the step: the component of n d across the gradient is kept exactly, which
// is Snell's law for a planar interface; where no real direction keeps it, the ray is reflected
// (total internal reflection).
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

void main() {
    ivec2 t = ivec2(gl_GlobalInvocationID.xy);
    ivec2 size = lightGridSize();
    if (any(greaterThanEqual(t, size))) return;
    uint light = push.light, j = push.plane;
    int prev = lightLayer(light, j - 1u), cur = lightLayer(light, j);
    vec3 fwd = frame.forward.xyz;
    float spacing = frame.sweep.y;
    vec3 lightDir = frame.lights[light].direction.xyz;

    vec3 p = lightTexelPoint(t, j);
    int objectHere = classify(p);
    if (isOpaque(objectHere)) {  // light does not enter opaque objects; the texel is not valid light
        imageStore(lightIntensity, ivec3(t, cur), vec4(0.0));
        imageStore(lightDirection, ivec3(t, cur), vec4(lightDir, 1.0));
        return;
    }

    // The back-trace map p -> p' of this texel and its four neighbours, with the directions the
    // same texels had on plane j-1; its Jacobian is the area ratio A_{j-1} / A_j (eq. 17-18).
    vec2 back[5];
    for (int k = 0; k < 5; ++k) {
        ivec2 tk = t + kNeighbours[k];
        vec3 dk = imageLoad(lightDirection, ivec3(clamp(tk, ivec2(0), size - 1), prev)).xyz;
        vec3 pk = lightTexelPoint(tk, j);
        back[k] = lightTexelCoord(pk - dk * (spacing / max(dot(dk, fwd), 1e-3)));
    }
    mat2 jacobian = mat2(0.5 * (back[2] - back[1]), 0.5 * (back[4] - back[3]));
    float gain = frame.shading.y;
    float areaRatio = clamp(abs(determinant(jacobian)), 1.0 / gain, gain);

    // Refine the back-traced point with the direction found there, then look the light up.
    LightSample s0 = lookupLight(back[0], light, prev);
    vec3 q = p - s0.direction * (spacing / max(dot(s0.direction, fwd), 1e-3));
    LightSample s = filteredLight(lightTexelCoord(q), light, prev, frame.shading.x);
    vec3 intensity = s.intensity;
    vec3 d = s.direction;
    float cosIn = max(dot(d, fwd), 1e-3);

    // Along the segment q -> p: bend by the index gradient, d/ds (n d) = grad n, sub-stepped where
    // the index changes; absorb by Beer-Lambert in the media crossed.
    vec3 seg = p - q;
    float len = length(seg);
    float width = frame.sweep.w;
    vec4 n0 = indexField(q, width), n1 = indexField(q + 0.5 * seg, width), n2 = indexField(p, width);
    bool bends = n0.w != n1.w || n1.w != n2.w ||
                 dot(n0.xyz, n0.xyz) + dot(n1.xyz, n1.xyz) + dot(n2.xyz, n2.xyz) > 0.0;
    vec3 tau = vec3(0.0);
    if (bends) {
        const int steps = 8;
        float h = len / float(steps);
        vec3 kick = vec3(0.0);  // integral of grad n along the segment
        for (int k = 0; k < steps; ++k) {
            vec3 x = q + seg * ((float(k) + 0.5) / float(steps));
            kick += indexField(x, width).xyz * h;
            tau += absorptionOf(classify(x)) * h;
        }
        d = bend(d, n0.w, kick, n2.w);
    } else {
        tau = absorptionOf(classify(q + 0.5 * seg)) * len;
    }
    intensity *= exp(-tau);

    // Fresnel transmission where the segment crosses into another medium (light reflected there
    // leaves the light sweep; at total internal reflection the bent direction carries it all).
    int objectBack = classify(q);
    if (objectBack != objectHere && !isOpaque(objectBack)) {
        vec3 nrm = outwardNormal(interfaceObject(objectBack, objectHere), p);
        float r = fresnelDielectric(abs(dot(nrm, s.direction)), iorOf(objectBack), iorOf(objectHere));
        if (r < 1.0) intensity *= 1.0 - r;
    }

    float cosOut = dot(d, fwd);
    if (cosOut <= 1e-3) {  // turned back against the sweep: this light cannot be followed further
        imageStore(lightIntensity, ivec3(t, cur), vec4(0.0, 0.0, 0.0, 1.0));
        imageStore(lightDirection, ivec3(t, cur), vec4(d, n2.w));
        return;
    }
    // Flux through the plane is conserved: I_j (d_j.f) A_j = I_{j-1} (d_{j-1}.f) A_{j-1}.
    intensity *= areaRatio * cosIn / cosOut;
    imageStore(lightIntensity, ivec3(t, cur), vec4(intensity, 1.0));
    imageStore(lightDirection, ivec3(t, cur), vec4(d, n2.w));
}
