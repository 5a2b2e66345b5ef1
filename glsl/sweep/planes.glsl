// Part of sweep.glsl: the boxes of the objects (clipping a ray to a box, the next box a ray
// enters, for the empty-space jumps; whether a segment comes near an object, a medium) and the
// depths of the planes.
#ifndef CAUSTICA_SWEEP_PLANES_GLSL
#define CAUSTICA_SWEEP_PLANES_GLSL

// Narrows [t0, t1] to the part of the ray x + t d inside the box lo..hi (slab method); false
// where none is left.
bool clipToBox(vec3 x, vec3 d, vec3 lo, vec3 hi, inout float t0, inout float t1) {
    for (int k = 0; k < 3; ++k) {
        if (abs(d[k]) < 1e-12) {
            if (x[k] < lo[k] || x[k] > hi[k]) return false;
        } else {
            float ta = (lo[k] - x[k]) / d[k], tb = (hi[k] - x[k]) / d[k];
            t0 = max(t0, min(ta, tb));
            t1 = min(t1, max(ta, tb));
        }
    }
    return t0 <= t1;
}

// The first t >= 0 where the ray x + t d enters an object's box grown by a small margin (0 where
// it is in one); false where it meets none.
bool nextBoxEntry(vec3 x, vec3 d, out float tEnter) {
    float margin = 1e-4 * length(frame.boundsMax.xyz - frame.boundsMin.xyz) + 1e-6;
    tEnter = 3.0e38;
    bool any = false;
    for (uint o = 0u; o < frame.objectCount; ++o) {
        if (!all(lessThanEqual(objectBoxMin(o).xyz, objectBoxMax(o).xyz))) continue;
        float t0 = 0.0, t1 = 3.0e38;
        if (clipToBox(x, d, objectBoxMin(o).xyz - margin, objectBoxMax(o).xyz + margin, t0, t1)) {
            tEnter = min(tEnter, t0);
            any = true;
        }
    }
    return any;
}

// Whether the ray x + t d (t >= 0) meets the box of any object, grown by a small margin: a view
// ray outside every object that meets no box crosses no surface and ends in the environment.
bool rayMeetsObjects(vec3 x, vec3 d) {
    float tEnter;
    return nextBoxEntry(x, d, tEnter);
}

// Whether object o's box meets the box lo..hi.
bool objectBoxMeets(uint o, vec3 lo, vec3 hi) {
    return all(lessThanEqual(objectBoxMin(o).xyz, hi)) && all(greaterThanEqual(objectBoxMax(o).xyz, lo));
}

// Whether the box around segment a-b, grown by `margin`, meets the box of any object.
bool nearObject(vec3 a, vec3 b, float margin) {
    vec3 lo = min(a, b) - margin, hi = max(a, b) + margin;
    for (uint o = 0u; o < frame.objectCount; ++o)
        if (objectBoxMeets(o, lo, hi)) return true;
    return false;
}

// Whether the box around segment a-b, grown by `margin`, meets the box of a transparent object
// or a metal mirror: away from them light travels straight and unabsorbed, and the medium need
// not be sampled.
bool nearTransparent(vec3 a, vec3 b, float margin) {
    if (!HAS_TRANSPARENT && !HAS_METAL) return false;  // specialized: no media, no mirrors
    vec3 lo = min(a, b) - margin, hi = max(a, b) + margin;
    for (uint o = 0u; o < frame.objectCount; ++o)
        if (redirectsLight(o) && objectBoxMeets(o, lo, hi)) return true;
    return false;
}

uint planeCount() { return uint(max(1.0, round(frame.planeCount))); }
float planeDepth(uint j) { return frame.firstPlaneDepth + float(j) * frame.planeSpacing; }
float depthOf(vec3 p) { return dot(p - frame.eye.xyz, frame.forward.xyz); }

#endif
