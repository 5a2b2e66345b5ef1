// The scene's evaluation and shading models, shared by every compute shader that needs them:
// the scene buffers (bindings 0-5), the packed object trees with their analytic gradients, the
// media, Fresnel and the BRDFs. It declares no images, no push constants and no workgroup size,
// so that passes with other bindings (the sweep, the reference) can include it.
#ifndef CAUSTICA_SCENE_GLSL
#define CAUSTICA_SCENE_GLSL

#include "caustica_shared.h"
// The functions the C++ engine runs too: quadrics, perturbations and the postfix programs'
// operations (quadricEval, addPerturbation, csgCombine), Fresnel and the BRDFs
// (fresnelDielectric, ggx, smithG1, cookTorrance, schlickZ, receiverBrdfCos, receiverLayeredBrdfCos,
// receiverDirectionalAlbedo) and PI.
#include "caustica_field.h"
#include "caustica_shading.h"

#ifdef CAUSTICA_SCENE_UBO  // the sweep's frame is a uniform buffer (see below)
layout(std140, set = 0, binding = BINDING_FRAME) uniform FrameUniforms { FrameParams frame; };
#else
layout(std430, set = 0, binding = BINDING_FRAME) readonly buffer FrameBuffer { FrameParams frame; };
#endif
layout(std430, set = 0, binding = BINDING_SHAPES) readonly buffer ShapeBuffer { GpuShape shapes[]; };
layout(std430, set = 0, binding = BINDING_PERTURBATIONS) readonly buffer PerturbationBuffer { GpuPerturbation perturbations[]; };
layout(std430, set = 0, binding = BINDING_NODES) readonly buffer NodeBuffer { GpuNode nodes[]; };
layout(std430, set = 0, binding = BINDING_OBJECTS) readonly buffer ObjectBuffer { GpuObject objects[]; };
layout(std430, set = 0, binding = BINDING_MATERIALS) readonly buffer MaterialBuffer { GpuMaterial materials[]; };
layout(std430, set = 0, binding = BINDING_TRANSFER) readonly buffer TransferBuffer { GpuTransferEntry transferEntries[]; };

// The same arrays as uniform buffers of fixed capacity (SCENE_UBO_*), for the sweep's shaders
// (CAUSTICA_SCENE_UBO) where the scene fits them (SPEC_SCENE_IN_UBO): CPU drivers load uniform
// buffers at a varying index several times faster than storage buffers. The accessors below
// read whichever holds the scene.
#ifdef CAUSTICA_SCENE_UBO
layout(constant_id = SPEC_SCENE_IN_UBO) const bool SCENE_IN_UBO = false;
layout(std140, set = 0, binding = BINDING_SHAPES_UBO) uniform ShapeUniforms { GpuShape shapesU[SCENE_UBO_SHAPES]; };
layout(std140, set = 0, binding = BINDING_PERTURBATIONS_UBO) uniform PerturbationUniforms { GpuPerturbation perturbationsU[SCENE_UBO_PERTURBATIONS]; };
layout(std140, set = 0, binding = BINDING_NODES_UBO) uniform NodeUniforms { GpuNode nodesU[SCENE_UBO_NODES]; };
layout(std140, set = 0, binding = BINDING_OBJECTS_UBO) uniform ObjectUniforms { GpuObject objectsU[SCENE_UBO_OBJECTS]; };
layout(std140, set = 0, binding = BINDING_MATERIALS_UBO) uniform MaterialUniforms { GpuMaterial materialsU[SCENE_UBO_MATERIALS]; };
#define SCENE_MEMBER(uniforms, storage, i, member) (SCENE_IN_UBO ? uniforms[i].member : storage[i].member)
#else
#define SCENE_MEMBER(uniforms, storage, i, member) (storage[i].member)
#endif
// One accessor per member (the uniform and the storage blocks' structs are distinct types; their
// members are not).
mat4 shapeQ(uint i) { return SCENE_MEMBER(shapesU, shapes, i, q); }
uint shapeFirstPerturbation(uint i) { return SCENE_MEMBER(shapesU, shapes, i, firstPerturbation); }
uint shapePerturbationCount(uint i) { return SCENE_MEMBER(shapesU, shapes, i, perturbationCount); }
mat4 perturbationQ(uint i) { return SCENE_MEMBER(perturbationsU, perturbations, i, q); }
float perturbationFactor(uint i) { return SCENE_MEMBER(perturbationsU, perturbations, i, factor); }
uint nodeOpcode(uint i) { return SCENE_MEMBER(nodesU, nodes, i, opcode); }
uint nodeShape(uint i) { return SCENE_MEMBER(nodesU, nodes, i, shape); }
uint objectFirstNode(uint i) { return SCENE_MEMBER(objectsU, objects, i, firstNode); }
uint objectNodeCount(uint i) { return SCENE_MEMBER(objectsU, objects, i, nodeCount); }
uint objectMaterial(uint i) { return SCENE_MEMBER(objectsU, objects, i, material); }
uint objectReceiverSlot(uint i) { return SCENE_MEMBER(objectsU, objects, i, receiverSlot); }
vec4 objectBoxMin(uint i) { return SCENE_MEMBER(objectsU, objects, i, boxMin); }
vec4 objectBoxMax(uint i) { return SCENE_MEMBER(objectsU, objects, i, boxMax); }
vec3 materialAbsorption(uint i) { return SCENE_MEMBER(materialsU, materials, i, absorption); }
float materialIor(uint i) { return SCENE_MEMBER(materialsU, materials, i, ior); }
vec3 materialAlbedo(uint i) { return SCENE_MEMBER(materialsU, materials, i, albedo); }
float materialSchlick(uint i) { return SCENE_MEMBER(materialsU, materials, i, schlick); }
float materialRoughness(uint i) { return SCENE_MEMBER(materialsU, materials, i, roughness); }
float materialCoat(uint i) { return SCENE_MEMBER(materialsU, materials, i, coat); }
float materialSubsurface(uint i) { return SCENE_MEMBER(materialsU, materials, i, subsurface); }
vec3 materialScattering(uint i) { return SCENE_MEMBER(materialsU, materials, i, scattering); }
float materialPhase(uint i) { return SCENE_MEMBER(materialsU, materials, i, phase); }
vec3 materialEmission(uint i) { return SCENE_MEMBER(materialsU, materials, i, emission); }
uint materialTransfer(uint i) { return SCENE_MEMBER(materialsU, materials, i, transfer); }
vec3 materialMetal(uint i) { return SCENE_MEMBER(materialsU, materials, i, metal); }

// Specialization constants (ids in caustica_shared.h). The defaults are the general case, so a
// pipeline built without constants (the reference shaders, the general sweep) handles any scene.
layout(constant_id = SPEC_MAX_PERTURBATIONS) const uint MAX_PERTURBATIONS = 0xFFFFFFFFu;
layout(constant_id = SPEC_HAS_CSG) const bool HAS_CSG = true;
layout(constant_id = SPEC_HAS_TRANSPARENT) const bool HAS_TRANSPARENT = true;
layout(constant_id = SPEC_HAS_REFRACTION) const bool HAS_REFRACTION = true;
layout(constant_id = SPEC_HAS_ABSORPTION) const bool HAS_ABSORPTION = true;
layout(constant_id = SPEC_HAS_COATED) const bool HAS_COATED = true;
layout(constant_id = SPEC_HAS_METAL) const bool HAS_METAL = true;
layout(constant_id = SPEC_HAS_SCATTERING) const bool HAS_SCATTERING = true;
layout(constant_id = SPEC_HAS_EMISSION) const bool HAS_EMISSION = true;
layout(constant_id = SPEC_HAS_TRANSFER) const bool HAS_TRANSFER = true;

#include "mesh.glsl"

// ---------------------------------------------------------------------------------------------
// Functions: value and analytic gradient packed as vec4(grad.xyz, value).

// F' = F + sum f_i R_i, R_i = Q_i^3 where Q_i >= 0 (C^2, grad R = 3 Q^2 grad Q).
vec4 shapeEval(uint s, vec3 p) {
    uint firstPert = shapeFirstPerturbation(s), pertCount = shapePerturbationCount(s);
    vec4 f = quadricEval(shapeQ(s), p);
    if (MAX_PERTURBATIONS == 0u) return f;  // specialized: the loop is compiled out
    for (uint i = 0u; i < min(pertCount, MAX_PERTURBATIONS); ++i) {
        uint k = firstPert + i;
        f = addPerturbation(f, perturbationQ(k), perturbationFactor(k), p);
    }
    return f;
}

// Runs the object's postfix program: union = max, intersect = min, subtract = min(a, -b).
vec4 objectEval(uint o, vec3 p) {
    if (!HAS_CSG) return shapeEval(nodeShape(objectFirstNode(o)), p);  // specialized: one shape per object
    uint first = objectFirstNode(o), count = objectNodeCount(o);
    // A single shape needs no stack (a dynamically indexed local array is slow on CPU drivers).
    if (count == 1u) return shapeEval(nodeShape(first), p);
    vec4 stack[CSG_STACK];
    int sp = 0;
    for (uint n = first; n < first + count; ++n) {
        uint op = nodeOpcode(n), shape = nodeShape(n);
        if (op == NODE_SHAPE) {
            stack[sp++] = shapeEval(shape, p);
        } else {
            vec4 b = stack[--sp];
            stack[sp - 1] = csgCombine(op, stack[sp - 1], b);
        }
    }
    return stack[0];
}

bool inBox(vec3 p, vec3 lo, vec3 hi) { return all(greaterThanEqual(p, lo)) && all(lessThanEqual(p, hi)); }
bool inBounds(vec3 p) { return inBox(p, frame.boundsMin.xyz, frame.boundsMax.xyz); }

// The object that owns point p: the last declared one whose inside holds it, or -1 (meshes have
// no inside).
int classify(vec3 p) {
    if (!inBounds(p)) return -1;
    for (int o = int(fieldObjectCount()) - 1; o >= 0; --o) {
        if (!inBox(p, objectBoxMin(o).xyz, objectBoxMax(o).xyz)) continue;
        if (objectEval(uint(o), p).w > 0.0) return o;
    }
    return -1;
}

GpuMaterial materialAt(uint i) {
    return GpuMaterial(materialAbsorption(i), materialIor(i), materialAlbedo(i), materialSchlick(i), materialRoughness(i),
                       HAS_COATED ? materialCoat(i) : 0.0, HAS_COATED ? materialSubsurface(i) : 0.0, 0.0,
                       materialScattering(i), materialPhase(i), materialEmission(i), materialTransfer(i),
                       materialMetal(i), 0.0);
}

// Receiver m's BRDF times n.l (caustica_shading.h's receiverLayeredBrdfCos: receiverBrdfCos where
// it has no coat; scenes without coats compile the layered code out, HAS_COATED).
vec3 materialBrdfCos(GpuMaterial m, vec3 n, vec3 v, vec3 l) {
    if (!HAS_COATED || m.coat <= 1.0) return receiverBrdfCos(m.albedo, m.schlick, n, v, l);
    return receiverLayeredBrdfCos(m.albedo, m.schlick, m.roughness, m.coat, m.subsurface > 0.5, n, v, l);
}
// What receiver m returns of a constant environment of radiance 1 toward view cos nv.
vec3 materialEnvAlbedo(GpuMaterial m, float nv) {
    if (!HAS_COATED || m.coat <= 1.0) return m.albedo;
    return receiverDirectionalAlbedo(m.albedo, m.roughness, m.coat, m.subsurface > 0.5, nv);
}

uint materialOf(int o) { return objectMaterial(o); }
// The material of receiver o where a ray met it: a mesh's albedo is its material's times the
// base colour of the triangle its last crossing met, which may also give Schlick's parameter.
GpuMaterial receiverMaterial(int o) {
    GpuMaterial m = materialAt(materialOf(o));
    if (isMeshObject(o)) {
        m.albedo *= meshHitSurface.albedo;
        if (meshHitSurface.schlick >= 0.0) m.schlick = meshHitSurface.schlick;
    }
    return m;
}
bool isOpaque(int o) { return o >= 0 && (!HAS_TRANSPARENT || materialIor(materialOf(o)) <= 0.0); }
// A metal mirror (opaque): light and view rays reflect off it by metalReflectance.
bool isMetal(int o) { return HAS_METAL && o >= 0 && materialMetal(materialOf(o)) != vec3(0.0); }
vec3 metalOf(int o) { return materialMetal(materialOf(o)); }
// Whether object o can turn light: a transparent medium or a metal mirror (the light near them
// is stepped, not carried straight).
bool redirectsLight(uint o) {
    return materialIor(objectMaterial(o)) > 0.0 || (HAS_METAL && materialMetal(objectMaterial(o)) != vec3(0.0));
}
float iorOf(int o) { return o < 0 ? 1.0 : max(materialIor(materialOf(o)), 1e-3); }
// Radiance in a medium of index n is n^2 times what it is in vacuum along the same ray (L / n^2 is
// conserved): the environment, defined outside every object, seen from inside medium o (a ray
// that leaves the bounds inside it) is n^2 times brighter, and a view ray refracted from index n1
// into n2 carries (n1 / n2)^2 of the radiance back.
float envInMedium(int o) {
    float n = isOpaque(o) ? 1.0 : iorOf(o);
    return n * n;
}
float radianceRatio(float n1, float n2) { return (n1 / n2) * (n1 / n2); }
vec3 absorptionOf(int o) { return o < 0 || !HAS_ABSORPTION ? vec3(0.0) : materialAbsorption(materialOf(o)); }

// ---------------------------------------------------------------------------------------------
// Transfer functions (caustica_shared.h, GpuTransferEntry): a material's properties as
// piecewise-linear functions of F' inside its object. Scenes without them compile all of this
// out (HAS_TRANSFER).

// The first entry of object o's transfer table + 1; 0 where o is homogeneous.
uint transferOf(int o) {
    if (!HAS_TRANSFER || o < 0 || uint(o) >= fieldObjectCount()) return 0u;
    return materialTransfer(materialOf(o));
}
// The first point of key `key` (TRANSFER_*) in the table that starts at entry t, and their count.
uvec2 transferPoints(uint t, uint key) {
    GpuTransferEntry h = transferEntries[t];
    vec4 counts = vec4(h.value, h.at);
    uint first = t + 1u;
    for (uint k = 0u; k < key; ++k) first += uint(counts[k]);
    return uvec2(first, uint(counts[key]));
}
// The piecewise-linear function through points p (first, count; count >= 1) at F' = f, clamped
// to its first and last values outside them, and its slope d/dF' (0 where it is clamped).
vec3 transferValue(uvec2 p, float f, out vec3 slope) {
    slope = vec3(0.0);
    GpuTransferEntry a = transferEntries[p.x];
    if (f <= a.at) return a.value;
    for (uint i = 1u; i < min(p.y, TRANSFER_MAX_POINTS); ++i) {
        GpuTransferEntry b = transferEntries[p.x + i];
        if (f <= b.at) {
            slope = (b.value - a.value) / (b.at - a.at);
            return a.value + slope * (f - a.at);
        }
        a = b;
    }
    return a.value;
}
// Key `key` of object o at x, or `constant` where o has no points of that key.
vec3 transferAt(int o, uint key, vec3 x, vec3 constant) {
    uint t = transferOf(o);
    if (t == 0u) return constant;
    uvec2 p = transferPoints(t - 1u, key);
    if (p.y == 0u) return constant;
    vec3 slope;
    return transferValue(p, objectEval(uint(o), x).w, slope);
}
// The largest value of key `key` of object o anywhere inside it, or `constant`.
vec3 transferMax(int o, uint key, vec3 constant) {
    uint t = transferOf(o);
    if (t == 0u) return constant;
    uvec2 p = transferPoints(t - 1u, key);
    if (p.y == 0u) return constant;
    vec3 m = vec3(0.0);
    for (uint i = 0u; i < min(p.y, TRANSFER_MAX_POINTS); ++i) m = max(m, transferEntries[p.x + i].value);
    return m;
}

// The medium of object o at point x inside it. Homogeneous media return their material's
// constants; a material with a transfer function evaluates it at x (through F'(x)).
vec3 absorptionAt(int o, vec3 x) {
    if (!HAS_ABSORPTION) return vec3(0.0);
    return transferAt(o, TRANSFER_ABSORPTION, x, absorptionOf(o));
}
vec3 scatteringOf(int o) { return o < 0 || !HAS_SCATTERING ? vec3(0.0) : materialScattering(materialOf(o)); }
vec3 scatteringAt(int o, vec3 x) {
    if (!HAS_SCATTERING) return vec3(0.0);
    return transferAt(o, TRANSFER_SCATTERING, x, scatteringOf(o));
}
vec3 emissionAt(int o, vec3 x) {
    if (!HAS_EMISSION) return vec3(0.0);
    return transferAt(o, TRANSFER_EMISSION, x, o < 0 ? vec3(0.0) : materialEmission(materialOf(o)));
}
float phaseOf(int o) { return o < 0 || !HAS_SCATTERING ? 0.0 : materialPhase(materialOf(o)); }
// Absorption plus scattering at x: what a beam through the medium loses per metre.
vec3 extinctionAt(int o, vec3 x) { return absorptionAt(o, x) + scatteringAt(o, x); }
// An upper bound of o's extinction (absorption + scattering) anywhere inside it, per channel: the
// majorant of delta tracking.
vec3 extinctionBound(int o) {
    vec3 absorption = HAS_ABSORPTION ? transferMax(o, TRANSFER_ABSORPTION, absorptionOf(o)) : vec3(0.0);
    vec3 scattering = HAS_SCATTERING ? transferMax(o, TRANSFER_SCATTERING, scatteringOf(o)) : vec3(0.0);
    return absorption + scattering;
}

// The length the transfer functions' steps take at most (TRANSFER_MAX_STEP of the bounds' diagonal).
float transferStep() { return TRANSFER_MAX_STEP * length(frame.boundsMax.xyz - frame.boundsMin.xyz); }

// The integral over F' of the piecewise-linear function through points p (count >= 1) from its
// first point's `at` to f, clamped values included (negative below the first point).
vec3 transferIntegral(uvec2 p, float f) {
    GpuTransferEntry a = transferEntries[p.x];
    if (f <= a.at) return a.value * (f - a.at);
    vec3 sum = vec3(0.0);
    for (uint i = 1u; i < min(p.y, TRANSFER_MAX_POINTS); ++i) {
        GpuTransferEntry b = transferEntries[p.x + i];
        if (f <= b.at) {
            float u = (f - a.at) / (b.at - a.at);
            return sum + (f - a.at) * (a.value + 0.5 * u * (b.value - a.value));
        }
        sum += 0.5 * (a.value + b.value) * (b.at - a.at);
        a = b;
    }
    return sum + a.value * (f - a.at);
}

// The optical depth (extinction, absorption + scattering, integrated per channel) of medium o
// along the straight segment a -> b: the constants times the length where o is homogeneous. A
// key that is a transfer function of F' is integrated over steps of at most transferStep()
// (between 2 and TRANSFER_MAX_SAMPLES of them) over each of which F' is taken as linear between
// its values at the step's ends: the step's depth is then exact, h (S(F1) - S(F0)) / (F1 - F0)
// with S the integral of the function over F' (transferIntegral), so that a jump of the absorption
// (a stiff transfer function) is integrated to where F' crosses it, not to the nearest sample.
vec3 opticalDepth(int o, vec3 a, vec3 b) {
    float len = length(b - a);
    uint t = transferOf(o);
    uvec2 pa = t == 0u || !HAS_ABSORPTION ? uvec2(0u) : transferPoints(t - 1u, TRANSFER_ABSORPTION);
    uvec2 ps = t == 0u || !HAS_SCATTERING ? uvec2(0u) : transferPoints(t - 1u, TRANSFER_SCATTERING);
    vec3 tau = (pa.y == 0u ? absorptionOf(o) : vec3(0.0)) * len + (ps.y == 0u ? scatteringOf(o) : vec3(0.0)) * len;
    if (pa.y == 0u && ps.y == 0u) return tau;
    int steps = clamp(int(ceil(len / transferStep())), 2, int(TRANSFER_MAX_SAMPLES));
    float h = len / float(steps);
    vec3 slope, s0 = vec3(0.0);
    float f0 = 0.0;
    // (One field evaluation in the loop: CPU drivers inline every call, and compile each copy.)
    for (int k = 0; k <= steps; ++k) {
        float f1 = objectEval(uint(o), mix(a, b, float(k) / float(steps))).w;
        // Both keys' integrals over F' (a key without points adds nothing here).
        vec3 s1 = (pa.y > 0u ? transferIntegral(pa, f1) : vec3(0.0)) + (ps.y > 0u ? transferIntegral(ps, f1) : vec3(0.0));
        float df = f1 - f0;
        // Where F' hardly changes over the step the difference quotient loses its digits: the
        // functions' values at the middle instead.
        if (k > 0) {
            float fm = 0.5 * (f0 + f1);
            tau += abs(df) > 1e-4 * max(abs(f0), 1.0)
                       ? (s1 - s0) * (h / df)
                       : ((pa.y > 0u ? transferValue(pa, fm, slope) : vec3(0.0)) +
                          (ps.y > 0u ? transferValue(ps, fm, slope) : vec3(0.0))) * h;
        }
        f0 = f1;
        s0 = s1;
    }
    return tau;
}

// Whether object o's index varies inside it (a transfer function of ior): rays inside it march
// (gradedStep) instead of going straight.
bool isGraded(int o) {
    uint t = transferOf(o);
    return HAS_REFRACTION && t != 0u && transferPoints(t - 1u, TRANSFER_IOR).y > 0u;
}
// The index of object o at x inside it and its gradient n'(F') grad F', as vec4(grad n, n).
vec4 iorAt(int o, vec3 x) {
    uint t = transferOf(o);
    uvec2 p = t == 0u ? uvec2(0u) : transferPoints(t - 1u, TRANSFER_IOR);
    if (p.y == 0u) return vec4(0.0, 0.0, 0.0, iorOf(o));
    vec4 f = objectEval(uint(o), x);
    vec3 slope;
    float n = max(transferValue(p, f.w, slope).x, 1e-3);
    return vec4(slope.x * f.xyz, n);
}

// One step of a ray at x with direction d through the graded index of object o: the ray equation
// d/ds (n dx/ds) = grad n, integrated for the optical direction v = n d by the midpoint rule,
// v(s + h) = v(s) + h grad n(x + d h / 2). The step is at most hMax and transferStep() long, and
// turns the ray by at most TRANSFER_MAX_TURN radians (h |grad n across d| / n). Returns h; the
// ray moves along `chord` (the direction at the step's middle: the caller looks for crossings on
// the straight piece x -> x + chord h), and d ends as the direction there.
float gradedStep(int o, vec3 x, inout vec3 d, float hMax, out vec3 chord) {
    vec4 n0 = vec4(0.0), nm = vec4(0.0);
    float h = 0.0;
    // Two evaluations of the index, at x and at the step's middle, from one call (CPU drivers
    // inline every call).
    for (int k = 0; k < 2; ++k) {
        vec4 n = iorAt(o, x + 0.5 * h * d);
        if (k == 1) {
            nm = n;
            break;
        }
        n0 = n;
        float across = length(n0.xyz - dot(n0.xyz, d) * d);
        h = min(hMax, transferStep());
        if (across > 0.0) h = min(h, TRANSFER_MAX_TURN * n0.w / across);
        h = max(h, 1e-3 * transferStep());
    }
    vec3 v = n0.w * d;
    chord = normalize(v + 0.5 * h * nm.xyz);
    d = normalize(v + h * nm.xyz);
    return h;
}

// The object whose surface separates `from` and `to`: entering a later object, or leaving `from`.
int interfaceObject(int from, int to) { return to > from ? to : from; }

// Outward unit normal of object o at p (F' grows inwards); of a mesh, the normal of the triangle
// its last crossing met, on the side the ray came from.
vec3 outwardNormal(int o, vec3 p) {
    if (isMeshObject(o)) return meshHitSurface.nOut;
    vec3 g = objectEval(uint(o), p).xyz;
    float l = length(g);
    return l > 0.0 ? -g / l : vec3(0.0, 0.0, 1.0);
}

// Refractive index smoothed over `width` metres around every transparent surface, composited in
// declaration order so that later objects win: n = n_prev + (n_o - n_prev) S(F'/(|grad F'| w)).
// Returns vec4(grad n, n).
vec4 indexField(vec3 p, float width) {
    vec4 field = vec4(0.0, 0.0, 0.0, 1.0);
    if (!HAS_REFRACTION || !inBounds(p)) return field;  // every index is 1: a constant field
    for (uint o = 0u; o < fieldObjectCount(); ++o) {
        float nO = materialIor(objectMaterial(o));
        if (nO <= 0.0) continue;  // opaque: light does not pass, nothing to bend
        if (!inBox(p, objectBoxMin(o).xyz - width, objectBoxMax(o).xyz + width)) continue;
        vec4 f = objectEval(o, p);
        // A graded index inside (a transfer function of ior): n(F') and its gradient, blended in
        // as the constant index is (n = n_prev + (n(F') - n_prev) S).
        vec3 gradO = vec3(0.0);
        if (isGraded(int(o))) {
            vec4 g = iorAt(int(o), p);
            nO = g.w;
            gradO = g.xyz;
        }
        float gl = length(f.xyz);
        if (gl < 1e-20) continue;
        float s = f.w / (gl * width);
        if (s <= -1.0) continue;
        float t = 1.0, dt = 0.0;
        if (s < 1.0) {
            t = 0.5 + 0.75 * s - 0.25 * s * s * s;  // C1 step from -1 to 1
            dt = 0.75 * (1.0 - s * s);
        }
        vec3 gradT = dt / width * (f.xyz / gl);
        field.xyz = (1.0 - t) * field.xyz + t * gradO + (nO - field.w) * gradT;
        field.w = mix(field.w, nO, t);
    }
    return field;
}

#endif
