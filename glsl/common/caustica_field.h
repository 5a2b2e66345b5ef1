// The functions that define the objects, written once for the shaders (scene.glsl runs them on
// the packed scene's buffers) and the CPU evaluator (engine/src/evaluate.cpp, in double
// precision): a quadric, the perturbations that make a shape F' = F + sum f_i R_i, and the
// combination of two operands of an object's postfix program. Values and gradients travel packed
// as real4(grad.xyz, value). The types are caustica_math.h's; the C++ namespace caustica::field.
#ifndef CAUSTICA_FIELD_H
#define CAUSTICA_FIELD_H

#include "caustica_shared.h"
#include "caustica_math.h"

CAUSTICA_SHARED_BEGIN(field)
#ifdef __cplusplus
using gpu::NODE_INTERSECT;
using gpu::NODE_UNION;
#endif

// F = h^T q h with h = (p, 1); q is symmetric, so grad F = 2 (q h).xyz.
CAUSTICA_SHARED_FN real4 quadricEval(realmat4 q, real3 p) {
    real4 h = real4(p, 1.0);
    real4 qh = q * h;
    return real4(2.0 * real3(qh), dot(h, qh));
}

// f with one perturbation more, of form factor `factor` and quadric q: f + factor R, where
// R = Q^3 where Q >= 0 and 0 elsewhere (C^2: grad R = 3 Q^2 grad Q).
CAUSTICA_SHARED_FN real4 addPerturbation(real4 f, realmat4 q, real factor, real3 p) {
    real4 r = quadricEval(q, p);
    if (r.w > 0.0) {
        real r2 = r.w * r.w;
        f += factor * real4(3.0 * r2 * real3(r), r2 * r.w);
    }
    return f;
}

// One operation of an object's postfix program on the operands a, b (NODE_* of
// caustica_shared.h): union = max, intersect = min, subtract = min(a, -b). The chosen operand
// brings its gradient along.
CAUSTICA_SHARED_FN real4 csgCombine(uint op, real4 a, real4 b) {
    if (op == NODE_UNION) return a.w >= b.w ? a : b;
    if (op == NODE_INTERSECT) return a.w <= b.w ? a : b;
    return a.w <= -b.w ? a : -b;
}

CAUSTICA_SHARED_END

#endif  // CAUSTICA_FIELD_H
