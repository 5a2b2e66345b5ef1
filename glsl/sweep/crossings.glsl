// Part of sweep.glsl: where a ray's straight piece changes owner: crossings solved for
// (nextCandidate, solvedOwner), probed (probeOwner) and located by bisection (bisectOwner), with
// their tolerances and the probes per plane step.
#ifndef CAUSTICA_SWEEP_CROSSINGS_GLSL
#define CAUSTICA_SWEEP_CROSSINGS_GLSL

// Where every shape's perturbations fit the crossing search (crossing.glsl; FrameParams.shapes.x
// says so for the general pipelines) the crossings are solved for, not probed: the owner can only
// change where the ray meets a shape's surface (a quadric's roots in closed form, a perturbed
// shape's sign changes of F' by interval bounds and bisection, as in the reference), an object's
// box or the bounds, so probeOwner finds those places instead of sampling the piece, and nothing
// is left to bisect. (Shapes with more perturbations are probed and bisected.)
bool solvedCrossings() { return MAX_PERTURBATIONS <= SWEEP_SOLVED_PERTURBATIONS || frame.viewSolvesCrossings != 0u; }
// The light rays solve for their crossings only where every shape is a plain quadric: they look
// one plane step ahead at a time, and over so short a piece four probes of a perturbed shape cost
// less than its interval search (FrameParams.shapes.z says so for the general pipelines).
bool lightSolvesCrossings() { return MAX_PERTURBATIONS == 0u || frame.lightSolvesCrossings != 0u; }

// The tolerance of solved crossings (metres): a surface within it past a piece's end is crossed on
// that piece, and one within it of a piece's start was crossed before. A light ray restarts on
// every plane from its stored position, which rounding may put on either side of a surface that
// the plane passes through (a flat face parallel to the planes); so a piece ending on a surface
// crosses it, and the next piece takes its medium from just past its start.
float crossingEps() { return 1e-6 * max(1.0, length(frame.boundsMax.xyz - frame.boundsMin.xyz)); }
// The narrowest interval the search for a perturbed shape's surface splits (1e-5 of the bounds'
// diagonal, the reference's own): a shell thinner than it may be stepped over.
float crossingLeaf() { return 1e-5 * length(frame.boundsMax.xyz - frame.boundsMin.xyz); }

// Locates the first change of owner on [a, b] (from `medium` to something else) by bisection;
// returns the new owner, with a, b narrowed around the crossing (a solved
// crossing's bracket is narrow already).
int bisectOwner(inout vec3 a, inout vec3 b, int medium, int objectB, int steps) {
    if (distance(a, b) <= 2.5 * crossingEps()) return objectB;  // solved for: located already
    for (int k = 0; k < steps; ++k) {
        vec3 m = 0.5 * (a + b);
        int om = classify(m);
        if (om == medium) a = m;
        else { b = m; objectB = om; }
    }
    return objectB;
}

// Where on (after, hi] the ray x + s d may change owner, the first place, or -1: the surfaces of
// every shape of every object whose box the ray meets there, where it enters or leaves that box,
// and where it enters or leaves the bounds. Each shape is solved from the ray's point nearest its
// object's box centre: far from the object the terms of the quadratics grow and a grazing chord is
// lost to rounding.
float nextCandidate(vec3 x, vec3 d, float after, float hi) {
    float best = hi;
    bool found = false;
    float leaf = crossingLeaf(), eps = crossingEps();
    for (uint o = 0u; o < fieldObjectCount(); ++o) {
        vec3 lo = objectBoxMin(o).xyz, hiB = objectBoxMax(o).xyz;
        float margin = 1e-4 * length(hiB - lo) + 1e-6;
        float b0 = 0.0, b1 = 3.0e38;
        if (!clipToBox(x, d, lo - margin, hiB + margin, b0, b1) || !(min(best, b1) > max(after, b0))) continue;
        float e0 = 0.0, e1 = 3.0e38;  // the box itself: classify tests it
        if (clipToBox(x, d, lo, hiB, e0, e1)) {
            if (e0 > after && e0 <= best) { best = e0; found = true; }
            if (e1 > after && e1 <= best) { best = e1; found = true; }
        }
        float s0 = max(0.0, dot(0.5 * (lo + hiB) - x, d));
        vec3 origin = x + d * s0;
        uint first = objectFirstNode(o), count = HAS_CSG ? objectNodeCount(o) : 1u;
        for (uint n = first; n < first + count; ++n) {
            uint op = nodeOpcode(n), shape = nodeShape(n);
            if (op != NODE_SHAPE) continue;
            float from = max(after, b0), to = min(best, b1);
            if (!(to > from)) break;
            if (MAX_PERTURBATIONS == 0u || shapePerturbationCount(shape) == 0u) {  // a quadric: its roots
                vec2 r = s0 + quadraticRoots(rayQuadric(shapeQ(shape), origin, d));
                float root = r.x > from ? r.x : r.y;
                if (root > from && root <= to) {
                    best = root;
                    found = true;
                }
                continue;
            }
            loadShape(shape, origin, d);
            float tBefore, tAfter;
            if (firstCrossing(from - s0, to - s0, leaf, eps, tBefore, tAfter)) {
                best = s0 + tAfter;
                found = true;
            }
        }
    }
    float e0 = 0.0, e1 = 3.0e38;
    if (clipToBox(x, d, frame.boundsMin.xyz, frame.boundsMax.xyz, e0, e1)) {
        if (e0 > after && e0 <= best) { best = e0; found = true; }
        if (e1 > after && e1 <= best) { best = e1; found = true; }
    }
    return found ? best : -1.0;
}

// probeOwner with solvedCrossings(): the first candidate place on the piece past which the owner
// is another, with a, b just either side of it.
int solvedOwner(vec3 x, vec3 d, float t, int medium, out vec3 a, out vec3 b) {
    float eps = crossingEps();
    float after = eps;
    for (uint k = 0u; k < frame.crossingCandidates; ++k) {  // at most every candidate
        float s = nextCandidate(x, d, after, t + eps);
        if (s < 0.0) break;
        float past = s + eps;
        int o = classify(x + d * past);
        if (o != medium) {
            a = x + d * max(s - eps, 0.0);
            b = x + d * past;
            return o;
        }
        after = s;
    }
    a = x;
    b = x + d * t;
    return medium;
}

// The first mesh triangle on the part of the piece x -> x + d t (t in (0, t]) inside the bounds
// (outside them there is nothing): its distance along the piece (t where none) and its mesh object
// (-1 where none), its surface in meshHitSurface.
float meshCrossing(vec3 x, vec3 d, float t, out int object) {
    object = -1;
    float t0 = 0.0, t1 = t;
    MeshHit h;
    if (!clipToBox(x, d, frame.boundsMin.xyz, frame.boundsMax.xyz, t0, t1) || !meshIntersect(x, d, max(t0, 0.0), t1, h))
        return t;
    object = meshObjectOf(h);
    meshHitSurface = meshSurfaceOf(h, d);
    return h.t;
}

// probeOwner over the functional objects alone.
int probeFields(vec3 x, vec3 d, float t, int medium, int probes, bool solve, out vec3 a, out vec3 b) {
    if (solve) return solvedOwner(x, d, t, medium, a, b);
    float t0 = 0.0, t1 = t;
    a = x;
    b = x + d * t;
    if (!clipToBox(x, d, frame.boundsMin.xyz, frame.boundsMax.xyz, t0, t1)) return classify(b);  // it misses the bounds
    float end = t1 < t ? mix(t0, t1, 1.0 - 1e-4) : t;
    for (int k = 1; k <= probes; ++k) {
        vec3 y = x + d * mix(t0, end, float(k) / float(probes));
        int o = classify(y);
        if (o != medium) {
            b = y;
            return o;
        }
        a = y;
    }
    if (end < t) {  // beyond the bounds: outside every object
        b = x + d * t;
        return classify(b);
    }
    return medium;
}

// Looks for a surface on the straight piece x -> x + d t of a ray in `medium`: the owner at the
// first of `probes` evenly spaced points over the part of the piece inside the bounds (outside
// them nothing is inside any object) that lies in another medium, with a, b the probes either
// side of it; `medium` where the whole piece stays in it. A feature thinner than the piece but
// thicker than 1 / probes of it is not stepped over, and the last probe lies just inside the
// bounds where the piece leaves them, so that a receiver the bounds clip to a layer thinner than
// a plane step (a floor) is found where the rays leave through it. With `solve` the crossing is
// solved for instead (solvedOwner). Mesh triangles on the piece are crossings too (meshCrossing).
int probeOwner(vec3 x, vec3 d, float t, int medium, int probes, bool solve, out vec3 a, out vec3 b) {
    if (!sceneHasMeshes()) return probeFields(x, d, t, medium, probes, solve, a, b);
    // A mesh triangle on the piece: the functional objects are looked at only before it, and
    // where none of them changes the owner first the ray crosses into the mesh there (a, b within
    // the solved crossings' tolerance, so that bisectOwner keeps it).
    int mesh;
    float tm = meshCrossing(x, d, t, mesh);
    int o = probeFields(x, d, tm, medium, probes, solve, a, b);
    if (mesh < 0 || o != medium) return o;
    float eps = crossingEps();
    a = x + d * max(tm - eps, 0.0);
    b = x + d * (tm + eps);
    return mesh;
}

// Probes per plane step: light rays look at four points (a quarter step); view rays, which run
// per pixel on every plane, at two (half a step).
const int kLightProbes = 4;
const int kViewProbes = 2;

#endif
