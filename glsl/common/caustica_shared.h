// Structs, binding numbers and sizes shared by the C++ engine and the GLSL shaders.
// Storage buffers use std430 and uniform buffers std140. Every member is named for what it holds;
// the structs keep C++ and GLSL layouts equal by starting every vec3/vec4/mat4 at a multiple of 16
// bytes (a vec3 is followed by a float that shares its 16 bytes) and padding each struct to a
// multiple of 16 (checked by the static_asserts below).
#ifndef CAUSTICA_SHARED_H
#define CAUSTICA_SHARED_H

#ifdef __cplusplus
#include <cstddef>
#include <cstdint>
#include <glm/glm.hpp>
namespace caustica::gpu {
using uint = std::uint32_t;
using vec2 = glm::vec2;
using vec3 = glm::vec3;
using vec4 = glm::vec4;
using uvec4 = glm::uvec4;
using mat4 = glm::mat4;
#define CAUSTICA_CONST inline constexpr uint
#else
#define CAUSTICA_CONST const uint
#endif

// Descriptor set 0 bindings.
CAUSTICA_CONST BINDING_FRAME = 0;            // FrameParams (the sweep's: a uniform buffer; the reference's: a storage buffer)
CAUSTICA_CONST BINDING_SHAPES = 1;           // GpuShape[]
CAUSTICA_CONST BINDING_PERTURBATIONS = 2;    // GpuPerturbation[]
CAUSTICA_CONST BINDING_NODES = 3;            // GpuNode[] (postfix programs, one per object)
CAUSTICA_CONST BINDING_OBJECTS = 4;          // GpuObject[]
CAUSTICA_CONST BINDING_MATERIALS = 5;        // GpuMaterial[]
CAUSTICA_CONST BINDING_LIGHT_INTENSITY = 6;  // image2DArray rgba32f: rgb intensity; layer 2*light + (plane & 1)
CAUSTICA_CONST BINDING_LIGHT_DIRECTION = 7;  // image2DArray rgba32f: xyz direction, w = index of refraction
CAUSTICA_CONST BINDING_VIEW_POSITION = 8;    // image2D rgba32f: xyz position, w = state (see VIEW_*)
CAUSTICA_CONST BINDING_VIEW_DIRECTION = 9;   // image2D rgba32f: xyz direction, w = medium (object index + 1, 0 = outside; at VIEW_RECEIVER the receiver + 1)
CAUSTICA_CONST BINDING_VIEW_RADIANCE = 10;   // image2D rgba32f: rgb accumulated radiance, a = opacity
CAUSTICA_CONST BINDING_VIEW_THROUGHPUT = 11; // image2D rgba32f: rgb throughput of the path, w = beam widening (at VIEW_RECEIVER the surface's object)
CAUSTICA_CONST BINDING_LIGHT_FLUX = 12;      // float[]: the ledger, then the flux splatted onto the next plane (LIGHT_FLUX_CHANNELS per texel and light)
CAUSTICA_CONST BINDING_LIGHT_RAYS = 13;      // vec4[]: the forward transport's light rays on even planes (LIGHT_RAY_VEC4S per ray and light)
CAUSTICA_CONST BINDING_LIGHT_RAYS_ODD = 14;  // vec4[]: the same on odd planes (two buffers: each stays within maxStorageBufferRange longer)
CAUSTICA_CONST BINDING_VIEW_RECORDS = 15;    // vec4[]: the light queries the view rays leave (VIEW_RECORD_VEC4S per record, VIEW_RECORDS_PER_PIXEL per pixel)
CAUSTICA_CONST BINDING_RECORD_INDEX = 16;    // uint[]: the records bucketed by plane (see RECORD_INDEX_*)
CAUSTICA_CONST BINDING_RECORD_DISPATCH = 17; // uint[]: per plane the indirect dispatch (x, y, z) that answers its records
CAUSTICA_CONST BINDING_LIGHT_PLAN = 18;      // uvec4[]: per light and plane, the texels whose rays the light passes step (x0, y0, x1, y1)
CAUSTICA_CONST BINDING_LIGHT_QUEUE = 19;     // uint[]: per light, plane and queue the rays counted, then per light and queue the rays to step (see LIGHT_QUEUE_*)
CAUSTICA_CONST BINDING_LIGHT_QUEUE_DISPATCH = 20;  // uint[]: per light, plane and queue the indirect dispatch (x, y, z) that steps them
CAUSTICA_CONST BINDING_SHAPES_UBO = 21;         // the scene's arrays 1-5 again, as uniform buffers of SCENE_UBO_* entries
CAUSTICA_CONST BINDING_PERTURBATIONS_UBO = 22;
CAUSTICA_CONST BINDING_NODES_UBO = 23;
CAUSTICA_CONST BINDING_OBJECTS_UBO = 24;
CAUSTICA_CONST BINDING_MATERIALS_UBO = 25;
CAUSTICA_CONST BINDING_MESH_NODES = 26;      // GpuBvhNode[]: the meshes' bounding volume hierarchy, node 0 its root
CAUSTICA_CONST BINDING_MESH_TRIANGLES = 27;  // GpuTriangle[], in the hierarchy's leaf order
CAUSTICA_CONST BINDING_MESH_SHADING = 28;    // GpuTriangleShading[], in the same order
CAUSTICA_CONST BINDING_MESH_MATERIALS = 29;  // GpuMeshMaterial[]
CAUSTICA_CONST BINDING_MESH_TEXELS = 30;     // uint[]: the base colour textures, one RGBA8 (sRGB) texel per uint
CAUSTICA_CONST BINDING_TRANSFER = 31;       // GpuTransferEntry[]: the materials' transfer functions (GpuMaterial.transfer)
CAUSTICA_CONST BINDING_COUNT = 32;

// The capacities of the scene's uniform buffers (each within 64 KiB, the least
// maxUniformBufferRange devices have): a scene that fits is read from them (SPEC_SCENE_IN_UBO).
CAUSTICA_CONST SCENE_UBO_SHAPES = 800;         // x 80 bytes
CAUSTICA_CONST SCENE_UBO_PERTURBATIONS = 800;  // x 80 bytes
CAUSTICA_CONST SCENE_UBO_NODES = 4096;         // x 16 bytes
CAUSTICA_CONST SCENE_UBO_OBJECTS = 1024;       // x 48 bytes
CAUSTICA_CONST SCENE_UBO_MATERIALS = 512;      // x 96 bytes

CAUSTICA_CONST WORKGROUP_X = 8;
CAUSTICA_CONST WORKGROUP_Y = 8;

CAUSTICA_CONST MAX_LIGHTS = 8;
CAUSTICA_CONST LIGHT_FLUX_CHANNELS = 6;  // rgb flux, then the flux-weighted direction xyz
// The light flux buffer starts with a ledger of the light the forward transport cannot follow,
// LIGHT_LEDGER_FLOATS per light (luminance flux, in texel units: the host multiplies by the
// texel's area): reflected at interfaces, and turned back against the sweep.
CAUSTICA_CONST LIGHT_LEDGER_FLOATS = 4;
CAUSTICA_CONST LIGHT_LEDGER_REFLECTED = 0;
CAUSTICA_CONST LIGHT_LEDGER_TURNED_BACK = 1;
CAUSTICA_CONST LIGHT_FLUX_HEADER = MAX_LIGHTS * LIGHT_LEDGER_FLOATS;
// A light ray of the forward transport: (grid position uv on its plane, flux r, g), (direction xyz, flux b).
CAUSTICA_CONST LIGHT_RAY_VEC4S = 2;
CAUSTICA_CONST MAX_SPLAT_RADIUS = 4;     // widest footprint of a light ray's splat, in texels either side
// The forward transport also deposits each light ray's flux where it meets a receiver, per
// receiver (opaque object) and light: LIGHT_FLUX_CHANNELS floats per texel of the light grid,
// after the splat targets, for the first MAX_RECEIVER_SLOTS opaque objects (GpuObject.receiverSlot).
CAUSTICA_CONST MAX_RECEIVER_SLOTS = 8;

// The view rays are traced through the whole sweep in one dispatch (view_trace.comp); where
// they need the light of a plane (a highlight on glass, a receiver that looks the light up) they
// leave a record, answered by view_answer.comp right after that plane's light is resolved.
// Record: (point xyz, plane), (normal facing the ray xyz, medium + 1), (towards the eye xyz,
// highlight roughness or RECORD_RECEIVER), (path throughput rgb, object crossed into + 1). An
// answered record holds (radiance rgb, RECORD_ANSWERED) in its first vec4. The records come from
// a pool (FrameParams.viewRecordPool) of VIEW_RECORDS_PER_PIXEL per pixel, as far as one storage
// buffer holds them; each pixel's form a list.
CAUSTICA_CONST VIEW_RECORD_VEC4S = 4;
CAUSTICA_CONST VIEW_RECORDS_PER_PIXEL = 4;
CAUSTICA_CONST VIEW_ANSWER_GROUP = WORKGROUP_X * WORKGROUP_Y;  // records answered per workgroup
#define RECORD_ANSWERED (-1.0)  // in an answered record's first w: its rgb is the radiance it adds
#define RECORD_RECEIVER (-1.0)  // in the third w: a receiver's light, not a highlight
#define RECORD_MEDIUM (-2.0)    // in the third w: the light a medium scatters towards the eye over a piece of the ray
// The record index: a header (records dropped beyond the pool, records taken), then per plane the
// count, the first sorted slot and a fill counter, per pixel its first record + 1, per record the
// next of its pixel + 1, and the record ids sorted by plane.
CAUSTICA_CONST RECORD_INDEX_HEADER = 4;
CAUSTICA_CONST RECORD_INDEX_DROPPED = 0;
CAUSTICA_CONST RECORD_INDEX_TOTAL = 1;

// light_classify.comp sorts the light rays of a plane into queues by the work their step needs,
// so that each light_splat.comp pipeline runs only the code its rays need (on CPU drivers every
// branch of a shader runs for every lane): rays whose step comes near a transparent object (media
// to cross, refraction), rays that go straight but may meet a receiver or an opaque object, and
// rays that go straight through empty space and land near resolved texels. Rays that go straight
// and land where nothing is resolved are moved by the classifier itself.
CAUSTICA_CONST LIGHT_QUEUE_MEDIA = 0;
CAUSTICA_CONST LIGHT_QUEUE_RECEIVER = 1;
CAUSTICA_CONST LIGHT_QUEUE_STRAIGHT = 2;
CAUSTICA_CONST LIGHT_QUEUES = 3;
CAUSTICA_CONST LIGHT_QUEUE_GROUP = WORKGROUP_X * WORKGROUP_Y;  // rays stepped per workgroup

// How light is carried from plane to plane (FrameParams.transport).
CAUSTICA_CONST LIGHT_SPLAT = 0;   // forward: light rays keep their own state and splat their flux onto each plane (conserves energy)
CAUSTICA_CONST LIGHT_GATHER = 1;  // backward: the paper's back-trace and per-plane area ratio
CAUSTICA_CONST CSG_STACK = 8;   // deepest postfix stack an object program may need

// Specialization constant ids (`layout(constant_id = ...)` in scene.glsl and sweep.glsl). Every
// default means "general": a pipeline built without constants handles any scene. The renderer
// specializes them from the scene's features (engine/include/caustica/features.hpp).
CAUSTICA_CONST SPEC_MAX_PERTURBATIONS = 100;  // uint: most perturbations on one shape (default ~0u: any)
CAUSTICA_CONST SPEC_HAS_CSG = 101;            // bool: some object is a tree (union/intersect/subtract)
CAUSTICA_CONST SPEC_HAS_TRANSPARENT = 102;    // bool: some material is transparent
CAUSTICA_CONST SPEC_HAS_REFRACTION = 103;     // bool: some transparent material has ior != 1
CAUSTICA_CONST SPEC_HAS_ABSORPTION = 104;     // bool: some transparent material absorbs
CAUSTICA_CONST SPEC_LIGHT_COUNT = 105;        // uint: lights of the sweep (default ~0u: FrameParams.lightCount)
CAUSTICA_CONST SPEC_SKIP_EMPTY_PIXELS = 106;  // bool: end view rays that can meet no object box (default off)
CAUSTICA_CONST SPEC_LIGHT_QUEUE = 107;        // uint: the queue light_splat.comp steps (default LIGHT_QUEUE_MEDIA: any ray)
CAUSTICA_CONST SPEC_HAS_MESHES = 109;         // bool: the scene has triangle meshes (default true)
CAUSTICA_CONST SPEC_HAS_COATED = 110;         // bool: some receiver has a coat (default true)
CAUSTICA_CONST SPEC_HAS_METAL = 120;          // bool: some object is a metal mirror (default true)
CAUSTICA_CONST SPEC_HAS_SCATTERING = 111;     // bool: some medium scatters (default true)
CAUSTICA_CONST SPEC_HAS_EMISSION = 112;       // bool: some medium emits (default true)
CAUSTICA_CONST SPEC_HAS_TRANSFER = 113;       // bool: some transparent material has a transfer function (default true)
CAUSTICA_CONST SPEC_SCENE_IN_UBO = 108;       // bool: the sweep reads the scene from its uniform buffers (default: storage buffers)

// Node opcodes of an object's postfix program.
CAUSTICA_CONST NODE_SHAPE = 0;      // push shape `arg`
CAUSTICA_CONST NODE_UNION = 1;      // pop b, a; push max(a, b)
CAUSTICA_CONST NODE_INTERSECT = 2;  // pop b, a; push min(a, b)
CAUSTICA_CONST NODE_SUBTRACT = 3;   // pop b, a; push min(a, -b)

// View ray states (VIEW_POSITION.w).
CAUSTICA_CONST VIEW_ALIVE = 0;
CAUSTICA_CONST VIEW_DONE = 1;
CAUSTICA_CONST VIEW_RECEIVER = 2;  // ended on a receiver with deposits: view_finish.comp shades it

// The sweep solves for the crossings (crossing.glsl, which holds a shape's perturbations in
// registers) where no shape has more perturbations than this; otherwise it probes.
CAUSTICA_CONST SWEEP_SOLVED_PERTURBATIONS = 4;

// A base quadric F = x^T q x (x homogeneous, q symmetric, world space) and its perturbations
// perturbations[first .. first + count).

struct GpuShape {
    mat4 q;
    uint firstPerturbation;
    uint perturbationCount;
    uint kind;  // dsl ShapeKind
    uint pad0;
};

// f * R(x), R = Q^3 where Q >= 0.
struct GpuPerturbation {
    mat4 q;
    float factor;  // the form factor f
    float pad0, pad1, pad2;
};

// One instruction of an object's postfix program.
struct GpuNode {
    uint opcode;  // NODE_*
    uint shape;   // NODE_SHAPE: the shape pushed
    uint pad0, pad1;
};

struct GpuObject {
    uint firstNode;
    uint nodeCount;
    uint material;
    uint receiverSlot;  // the receiver's deposit slot + 1 (0: none)
    vec4 boxMin;        // world-space box containing the object's inside (clipped by the bounds); w = 0
    vec4 boxMax;
};

struct GpuMaterial {
    vec3 absorption;  // rgb per metre
    float ior;        // 0 for an opaque receiver
    vec3 albedo;      // rgb
    float schlick;    // Schlick parameter (1 diffuse .. 0 mirror)
    float roughness;  // Cook-Torrance roughness of a transparent surface or a receiver's coat
    float coat;       // index of a receiver's dielectric coat (0: none)
    float subsurface; // 1: the coat covers a scattering medium (eq. 7); 0: a diffuse layer (eq. 6)
    float pad0;
    vec3 scattering;  // rgb scattering coefficient per metre of a participating medium
    float phase;      // Henyey-Greenstein mean cosine g of its phase function, -1 < g < 1
    vec3 emission;    // rgb radiance emitted per metre
    uint transfer;    // 0: homogeneous; else 1 + the first of its transfer function's entries
    vec3 metal;       // a metal mirror's reflectance at normal incidence (0: not a metal; ior is 0)
    float pad1;
};

// A material's transfer function (docs/method.md, "Transfer functions and graded index"): its
// properties as piecewise-linear functions of F' inside the object. Its table starts at entry
// GpuMaterial.transfer - 1 with a header holding the number of points of each key (TRANSFER_*:
// ior, absorption, scattering in `value`, emission in `at`, as floats), then each key's points
// in that order, sorted by increasing `at`. A key without points keeps the material's constant.
struct GpuTransferEntry {
    vec3 value;  // the key's value at `at` (ior: x)
    float at;    // F'
};
CAUSTICA_CONST TRANSFER_IOR = 0;
CAUSTICA_CONST TRANSFER_ABSORPTION = 1;
CAUSTICA_CONST TRANSFER_SCATTERING = 2;
CAUSTICA_CONST TRANSFER_EMISSION = 3;
CAUSTICA_CONST TRANSFER_KEYS = 4;
CAUSTICA_CONST TRANSFER_MAX_POINTS = 64;  // per key (the scene language's limit)
// A view or light ray inside a graded index marches by steps that turn it by at most
// TRANSFER_MAX_TURN radians (h |grad n| / n <= TRANSFER_MAX_TURN) and are at most
// TRANSFER_MAX_STEP of the bounds' diagonal; absorption that varies with F' is integrated by the
// midpoint rule over steps of at most the same length, and at most TRANSFER_MAX_SAMPLES of them
// on one straight segment.
#define TRANSFER_MAX_TURN 0.02
#define TRANSFER_MAX_STEP (1.0 / 256.0)
CAUSTICA_CONST TRANSFER_MAX_SAMPLES = 64;

// Triangle meshes. The triangles of every mesh lie in one bounding volume hierarchy; each mesh is
// also an object (GpuObject, after the functional ones: index >= FrameParams.fieldObjects) for its
// box, its material and its receiver slot. A node is a leaf of triangles [first, first + count)
// where count > 0; otherwise its children are nodes this + 1 and `first`.
struct GpuBvhNode {
    vec3 boxMin;
    uint first;
    vec3 boxMax;
    uint count;
};

// A triangle p0, p0 + e1, p0 + e2 of mesh object `object`, its glTF material `meshMaterial`.
struct GpuTriangle {
    vec3 p0;
    uint object;
    vec3 e1;
    uint meshMaterial;
    vec3 e2;
    uint flags;  // MESH_SMOOTH: the vertex normals are interpolated; else the face is flat
};
CAUSTICA_CONST MESH_SMOOTH = 1;
// The shaders' traversal stack: the hierarchy is at most kMaxBvhDepth nodes deep (mesh_bvh.hpp),
// and a traversal that keeps the farther child on the stack needs one entry fewer.
CAUSTICA_CONST MESH_TRAVERSAL_STACK = 47;

// The vertex normals (xyz) and texture coordinates (u in w; v0, v1, v2 in uvV.xyz) of a triangle.
struct GpuTriangleShading {
    vec4 n0;
    vec4 n1;
    vec4 n2;
    vec4 uvV;
};

// What the receivers' shading takes from a glTF material (docs/method.md): the albedo is the base
// colour (factor times texture), Schlick's parameter comes from the roughness.
struct GpuMeshMaterial {
    vec3 baseColor;       // linear rgb
    float schlick;        // < 0: the mesh's scene material gives it
    uint textureOffset;   // first texel in BINDING_MESH_TEXELS
    uint textureWidth;    // 0: no texture
    uint textureHeight;
    uint pad0;
};

struct GpuLight {
    vec3 direction;   // world space, unit, the direction of travel
    float deposits;   // 1: it deposits on receivers (render.deposits, kMinDepositTexels); 0: receivers look it up
    vec4 irradiance;  // rgb; w = 0
    // The light's grid: texel (u, v) of plane j lies at camera-space x, y = gridOrigin + (u, v) *
    // texel + j * gridShear. The shear follows the light, so light that is not refracted stays on
    // its texel from plane to plane (no resampling blur).
    vec2 gridOrigin;
    vec2 gridShear;
};

struct FrameParams {
    vec3 eye;
    float tanHalfFov;       // tan(fov / 2)
    vec3 right;             // camera x axis
    float aspect;           // width / height
    vec3 up;                // camera y axis
    float mediumStride;     // planes one in-scattering record covers (0: no scattering medium, or no records)
    vec3 forward;           // camera z axis (into the scene)
    float pad1;
    vec3 environment;       // rgb radiance of the surroundings
    float pad2;
    float firstPlaneDepth;  // depth of plane 0 (m, along forward)
    float planeSpacing;     // m
    float planeCount;
    float indexSmoothing;   // width of the band the index is smoothed over (m)
    vec2 pad3;              // (each light has its own grid origin and shear: GpuLight)
    vec2 lightTexel;        // the light grid's texel size dx, dy (m)
    float filterWidth;      // the light lookups' filter (texels)
    float maxGain;          // the gather transport's bound on the caustic gain
    float bisectionSteps;
    float transport;        // LIGHT_SPLAT or LIGHT_GATHER (host: lightTransportOf)
    vec3 boundsMin;
    float pad4;
    vec3 boundsMax;
    float pad5;
    uint width, height;            // the image
    uint lightWidth, lightHeight;  // the light grid
    uint objectCount;
    uint lightCount;
    uint receiverSlots;    // receiver slots with deposits (0: none)
    uint viewRecordPool;   // the pool of view records (0: none)
    uint viewSolvesCrossings;   // 1 where the view solves for the crossings (every shape's perturbations fit the search)
    uint crossingCandidates;    // the most candidates on a ray
    uint lightSolvesCrossings;  // 1 where the light does too (no perturbations)
    uint fieldObjects;          // objects 0 .. fieldObjects - 1 are functions (F'); the rest are meshes
    GpuLight lights[MAX_LIGHTS];
};

struct SweepPush {
    uint plane;   // index j of the plane written by this dispatch
    uint light;   // light index (light pass only)
    uint pad0;
    uint pad1;
    // Light passes: the texels this dispatch runs over (x0, y0, x1, y1; x1, y1 exclusive; the
    // dispatch covers x1 - x0 by y1 - y0 invocations from x0, y0), and the texels of plane j that
    // are swept (the light grid's texels near the bounds' cross-section with the plane: the others
    // hold light that has not entered the bounds yet, unchanged, or light that has left them for
    // good). View passes: unused.
    uvec4 texels;
    uvec4 swept;
    // Forward light pass: the texels of plane j-1 whose unrefracted light can land on swept ones
    // of plane j (a light ray still on its own texel outside them is unchanged by this plane).
    uvec4 sources;
    // Light passes: the texels of plane j whose light is resolved into the light images (the
    // others are read by no lookup; flux splatted there is dropped). View trace: x, y = the first
    // and last plane stepped.
    uvec4 resolved;
};

#ifdef __cplusplus
static_assert(sizeof(GpuShape) == 80 && offsetof(GpuShape, firstPerturbation) == 64);
static_assert(offsetof(GpuPerturbation, factor) == 64);
static_assert(offsetof(GpuObject, boxMin) == 16);
static_assert(offsetof(GpuMaterial, ior) == 12 && offsetof(GpuMaterial, albedo) == 16 &&
              offsetof(GpuMaterial, roughness) == 32);
static_assert(offsetof(GpuLight, deposits) == 12 && offsetof(GpuLight, irradiance) == 16 &&
              offsetof(GpuLight, gridShear) == 40);
static_assert(sizeof(GpuPerturbation) == 80);
static_assert(sizeof(GpuNode) == 16);
static_assert(sizeof(GpuObject) == 48);
static_assert(sizeof(GpuMaterial) == 96 && offsetof(GpuMaterial, scattering) == 48 &&
              offsetof(GpuMaterial, emission) == 64 && offsetof(GpuMaterial, metal) == 80);
static_assert(sizeof(GpuLight) == 48);
static_assert(sizeof(GpuTransferEntry) == 16 && offsetof(GpuTransferEntry, at) == 12);
static_assert(offsetof(FrameParams, firstPlaneDepth) == 80 && offsetof(FrameParams, lightTexel) == 104 &&
              offsetof(FrameParams, boundsMin) == 128 && offsetof(FrameParams, width) == 160 &&
              offsetof(FrameParams, objectCount) == 176 && offsetof(FrameParams, viewSolvesCrossings) == 192);
static_assert(offsetof(FrameParams, lights) == 208);
static_assert(sizeof(FrameParams) == 208 + 48 * MAX_LIGHTS);
static_assert(sizeof(SweepPush) == 80);
static_assert(sizeof(GpuBvhNode) == 32 && offsetof(GpuBvhNode, count) == 28);
static_assert(sizeof(GpuTriangle) == 48 && offsetof(GpuTriangle, flags) == 44);
static_assert(sizeof(GpuTriangleShading) == 64);
static_assert(sizeof(GpuMeshMaterial) == 32 && offsetof(GpuMeshMaterial, textureOffset) == 16);
}  // namespace caustica::gpu
#endif

#endif  // CAUSTICA_SHARED_H
