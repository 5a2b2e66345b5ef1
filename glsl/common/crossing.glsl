// The robust search for the surfaces of one shape along a ray, shared by the reference renderer
// and the sweep: the base quadric and the perturbations as quadratics along the ray, their ranges
// over an interval by interval arithmetic, and the first sign change of F' on an interval. The
// includer defines CROSSING_PERTURBATIONS, the most perturbations of one shape held in registers
// (a shape with more is searched with its first CROSSING_PERTURBATIONS only: the includer keeps
// such shapes away). Needs scene.glsl's accessors.
#ifndef CAUSTICA_CROSSING_GLSL
#define CAUSTICA_CROSSING_GLSL

const float INF = 1e30;

// ---------------------------------------------------------------------------------------------
// One shape along a ray x + t d: the base quadric and every perturbation are quadratics in t
// (coefficients A t^2 + B t + C, exact), so F'(t) = F(t) + sum f_i max(Q_i(t), 0)^3 is piecewise
// polynomial of degree <= 6 and its range over an interval is bounded by interval arithmetic.

vec3 shapeBase;
vec4 shapePert[CROSSING_PERTURBATIONS];  // xyz quadratic, w = form factor
int shapePertCount;

vec3 rayQuadric(mat4 q, vec3 o, vec3 d) {
    vec4 h = vec4(o, 1.0), e = vec4(d, 0.0);
    vec4 qh = q * h, qe = q * e;
    return vec3(dot(e, qe), 2.0 * dot(e, qh), dot(h, qh));
}

void loadShape(uint s, vec3 o, vec3 d) {
    shapeBase = rayQuadric(shapeQ(s), o, d);
    uint firstPert = shapeFirstPerturbation(s), pertCount = shapePerturbationCount(s);
    shapePertCount = min(int(pertCount), int(CROSSING_PERTURBATIONS));
    for (int i = 0; i < CROSSING_PERTURBATIONS; ++i) {  // a constant bound: the array stays in registers
        if (i >= shapePertCount) break;
        uint k = firstPert + uint(i);
        shapePert[i] = vec4(rayQuadric(perturbationQ(k), o, d), perturbationFactor(k));
    }
}

float quadAt(vec3 c, float t) { return (c.x * t + c.y) * t + c.z; }

// Exact range of a quadratic over [lo, hi].
vec2 quadRange(vec3 c, float lo, float hi) {
    float a = quadAt(c, lo), b = quadAt(c, hi);
    vec2 r = vec2(min(a, b), max(a, b));
    if (c.x != 0.0) {
        float tv = -c.y / (2.0 * c.x);
        if (tv > lo && tv < hi) {
            float v = quadAt(c, tv);
            r = vec2(min(r.x, v), max(r.y, v));
        }
    }
    return r;
}

float shapeAt(float t) {
    float f = quadAt(shapeBase, t);
    for (int i = 0; i < CROSSING_PERTURBATIONS; ++i) {
        if (i >= shapePertCount) break;
        float q = quadAt(shapePert[i].xyz, t);
        if (q > 0.0) f += shapePert[i].w * q * q * q;
    }
    return f;
}

// A bound on F' over [lo, hi] (each term's exact range, summed: conservative).
vec2 shapeRange(float lo, float hi) {
    vec2 r = quadRange(shapeBase, lo, hi);
    for (int i = 0; i < CROSSING_PERTURBATIONS; ++i) {
        if (i >= shapePertCount) break;
        vec2 q = max(quadRange(shapePert[i].xyz, lo, hi), vec2(0.0));
        vec2 cube = q * q * q;
        float f = shapePert[i].w;
        r += f >= 0.0 ? f * cube : f * cube.yx;
    }
    // Widen by the rounding of float arithmetic, so that no interval is dropped by a rounding.
    float slack = 1e-6 * (abs(r.x) + abs(r.y));
    return vec2(r.x - slack, r.y + slack);
}

const int kSearchStack = 26;

// Refines a sign change of F' on [lo, hi] by bisection, down to `tolerance` (0: to the float's
// precision).
void bisectCrossing(float lo, float hi, bool inLo, float tolerance, out float tBefore, out float tAfter) {
    for (int k = 0; k < 40; ++k) {
        if (hi - lo <= tolerance) break;
        float mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi) break;
        if ((shapeAt(mid) > 0.0) == inLo) lo = mid;
        else hi = mid;
    }
    tBefore = lo;
    tAfter = hi;
}

// A shape without perturbations is a quadratic in t: its crossings are its simple roots, found in
// closed form (the numerically stable pair q / A, C / q), each confirmed by the signs of F' on
// either side (`leaf` away, or `tolerance` where that is less) and refined by bisection.
// The real roots of A t^2 + B t + C (c = A, B, C) in increasing order, INF where there are fewer
// (a double root is none: F' touches zero without changing sign).
vec2 quadraticRoots(vec3 c) {
    float A = c.x, B = c.y, C = c.z;
    float r0 = INF, r1 = INF;
    if (abs(A) <= 1e-12 * (abs(B) + abs(C))) {
        if (B != 0.0) r0 = -C / B;
        return vec2(r0, r1);
    }
    float disc = B * B - 4.0 * A * C;
    if (disc < 0.0) return vec2(INF);
    float q = -0.5 * (B + (B >= 0.0 ? 1.0 : -1.0) * sqrt(disc));
    if (q == 0.0) return vec2(INF);  // B = C = 0: a double root at 0, no crossing
    r0 = q / A;
    r1 = C / q;
    return r0 <= r1 ? vec2(r0, r1) : vec2(r1, r0);
}

bool quadricCrossing(float a, float b, float leaf, float tolerance, out float tBefore, out float tAfter) {
    vec2 roots = quadraticRoots(shapeBase);
    float r0 = roots.x, r1 = roots.y;
    for (int k = 0; k < 2; ++k) {
        float r = k == 0 ? r0 : r1;
        float w = tolerance > 0.0 ? min(leaf, tolerance) : leaf;
        if (!(r > a - w) || !(r <= b + w)) continue;
        float lo = max(a, r - w), hi = min(b, r + w);
        if (!(hi > lo)) continue;
        bool inLo = shapeAt(lo) > 0.0, inHi = shapeAt(hi) > 0.0;
        if (inLo == inHi) continue;  // a touch (double root), or not past a yet
        bisectCrossing(lo, hi, inLo, tolerance, tBefore, tAfter);
        return true;
    }
    return false;
}

// First sign change of F' on (a, b]: depth-first, left-first subdivision that drops every
// interval whose bound excludes zero, down to intervals of width `leaf`, then bisection. A crossing
// pair closer than `leaf` (a feature thinner than that) can be missed; nothing wider can.
bool firstCrossing(float a, float b, float leaf, float tolerance, out float tBefore, out float tAfter) {
    tBefore = INF;
    tAfter = INF;
    if (!(b > a)) return false;
    if (shapePertCount == 0) return quadricCrossing(a, b, leaf, tolerance, tBefore, tAfter);
    leaf = max(leaf, (b - a) * (1.0 / 4194304.0));  // 2^22: the stack is deep enough for this
    float stackLo[kSearchStack], stackHi[kSearchStack];
    int sp = 0;
    stackLo[0] = a;
    stackHi[0] = b;
    sp = 1;
    while (sp > 0) {
        --sp;
        float lo = stackLo[sp], hi = stackHi[sp];
        vec2 r = shapeRange(lo, hi);
        if (r.x > 0.0 || r.y < 0.0) continue;
        if (hi - lo <= leaf || sp + 2 > kSearchStack) {
            float flo = shapeAt(lo), fhi = shapeAt(hi);
            bool inLo = flo > 0.0, inHi = fhi > 0.0;
            if (inLo == inHi) continue;  // a touch, or a feature thinner than the leaf
            bisectCrossing(lo, hi, inLo, tolerance, tBefore, tAfter);
            return true;
        }
        float mid = 0.5 * (lo + hi);
        stackLo[sp] = mid;
        stackHi[sp] = hi;
        ++sp;
        stackLo[sp] = lo;
        stackHi[sp] = mid;
        ++sp;
    }
    return false;
}

#endif
