// Part of scene.glsl: the triangle meshes (bindings BINDING_MESH_*): the closest triangle on a
// ray's straight piece, by a stack traversal of the bounding volume hierarchy (Moller-Trumbore
// per triangle), and what the receivers' shading takes from the triangle hit (normal, albedo,
// Schlick's parameter). Meshes are objects frame.fieldObjects .. frame.objectCount - 1: opaque,
// with no inside (classify never returns them), met only through meshCrossing.
#ifndef CAUSTICA_MESH_GLSL
#define CAUSTICA_MESH_GLSL

layout(constant_id = SPEC_HAS_MESHES) const bool HAS_MESHES = true;

layout(std430, set = 0, binding = BINDING_MESH_NODES) readonly buffer MeshNodeBuffer { GpuBvhNode meshNodes[]; };
layout(std430, set = 0, binding = BINDING_MESH_TRIANGLES) readonly buffer MeshTriangleBuffer { GpuTriangle meshTriangles[]; };
layout(std430, set = 0, binding = BINDING_MESH_SHADING) readonly buffer MeshShadingBuffer { GpuTriangleShading meshShading[]; };
layout(std430, set = 0, binding = BINDING_MESH_MATERIALS) readonly buffer MeshMaterialBuffer { GpuMeshMaterial meshMaterials[]; };
layout(std430, set = 0, binding = BINDING_MESH_TEXELS) readonly buffer MeshTexelBuffer { uint meshTexels[]; };

bool sceneHasMeshes() { return HAS_MESHES && frame.objectCount > frame.fieldObjects; }
bool isMeshObject(int o) { return HAS_MESHES && o >= int(frame.fieldObjects); }
// The objects that are functions (classify, the index field and the solved crossings run over them).
uint fieldObjectCount() { return HAS_MESHES ? frame.fieldObjects : frame.objectCount; }

// The closest triangle of a ray: its distance, index and barycentric coordinates.
struct MeshHit {
    float t;
    uint triangle;
    vec2 bary;  // weights of vertices 1 and 2
};

// Entry distance of the ray into the box (slab method, 1 / d given), 3e38 where it misses it
// within [tMin, tMax].
float meshBoxEntry(vec3 lo, vec3 hi, vec3 x, vec3 invD, float tMin, float tMax) {
    vec3 ta = (lo - x) * invD, tb = (hi - x) * invD;
    vec3 near = min(ta, tb), far = max(ta, tb);
    // The far side widened by the rounding of the three products (Ize 2013), so that a ray
    // grazing a box's face is not lost between two boxes.
    float t0 = max(max(near.x, near.y), max(near.z, tMin)), t1 = min(min(far.x, far.y), far.z);
    t1 = min(t1 + abs(t1) * 4e-7, tMax);
    return t0 <= t1 ? t0 : 3.0e38;
}


// The closest triangle on x + t d with t in (tMin, tMax], false where none lies there.
bool meshIntersect(vec3 x, vec3 d, float tMin, float tMax, out MeshHit hit) {
    hit.t = tMax;
    hit.triangle = 0u;
    hit.bary = vec2(0.0);
    if (!sceneHasMeshes()) return false;
    bool found = false;
    // Zero components become tiny ones, so that the slab test compares finite (huge) numbers.
    vec3 invD = 1.0 / mix(d, vec3(1e-30), lessThan(abs(d), vec3(1e-30)));
    uint stack[MESH_TRAVERSAL_STACK];
    int sp = 0;
    uint node = 0u;
    if (meshBoxEntry(meshNodes[0].boxMin, meshNodes[0].boxMax, x, invD, tMin, tMax) >= 3.0e38) return false;
    for (;;) {
        GpuBvhNode n = meshNodes[node];
        if (n.count > 0u) {
            for (uint i = n.first; i < n.first + n.count; ++i) {
                GpuTriangle tri = meshTriangles[i];
                vec3 pv = cross(d, tri.e2);
                float det = dot(tri.e1, pv);
                // Degenerate (a sliver whose determinant is rounding noise would report hits far
                // off it) or met edge-on: no hit.
                if (abs(det) <= 1e-6 * length(tri.e1) * length(tri.e2)) continue;
                float inv = 1.0 / det;
                vec3 tv = x - tri.p0;
                float u = dot(tv, pv) * inv;
                if (u < 0.0 || u > 1.0) continue;
                vec3 qv = cross(tv, tri.e1);
                float v = dot(d, qv) * inv;
                if (v < 0.0 || u + v > 1.0) continue;
                float t = dot(tri.e2, qv) * inv;
                if (t > tMin && t <= hit.t) {
                    hit.t = t;
                    hit.triangle = i;
                    hit.bary = vec2(u, v);
                    found = true;
                }
            }
        } else {
            uint left = node + 1u, right = n.first;
            float tl = meshBoxEntry(meshNodes[left].boxMin, meshNodes[left].boxMax, x, invD, tMin, hit.t);
            float tr = meshBoxEntry(meshNodes[right].boxMin, meshNodes[right].boxMax, x, invD, tMin, hit.t);
            if (tl < 3.0e38 || tr < 3.0e38) {
                bool leftFirst = tl <= tr;
                node = leftFirst ? left : right;
                float farT = leftFirst ? tr : tl;
                if (farT < 3.0e38 && sp < int(MESH_TRAVERSAL_STACK)) stack[sp++] = leftFirst ? right : left;
                continue;
            }
        }
        // Next: the nearest pending subtree that may still hold a closer triangle.
        if (sp == 0) break;
        node = stack[--sp];
    }
    return found;
}

int meshObjectOf(MeshHit h) { return int(meshTriangles[h.triangle].object); }

// The base colour texture of material m at uv (repeat, bilinear over linear colour).
vec3 srgbToLinear(vec3 c) { return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), greaterThan(c, vec3(0.04045))); }
vec3 meshTexel(GpuMeshMaterial m, ivec2 t) {
    ivec2 size = ivec2(int(m.textureWidth), int(m.textureHeight));
    t = ((t % size) + size) % size;
    return srgbToLinear(unpackUnorm4x8(meshTexels[m.textureOffset + uint(t.y * size.x + t.x)]).rgb);
}
vec3 meshBaseColor(uint material, vec2 uv) {
    GpuMeshMaterial m = meshMaterials[material];
    if (m.textureWidth == 0u) return m.baseColor;
    vec2 f = fract(uv) * vec2(float(m.textureWidth), float(m.textureHeight)) - 0.5;
    vec2 b = floor(f), w = f - b;
    ivec2 t = ivec2(b);
    vec3 c = mix(mix(meshTexel(m, t), meshTexel(m, t + ivec2(1, 0)), w.x),
                 mix(meshTexel(m, t + ivec2(0, 1)), meshTexel(m, t + ivec2(1, 1)), w.x), w.y);
    return m.baseColor * c;
}

// What the shading takes from the triangle a ray met: the normal (interpolated where the file
// gives vertex normals, the face's otherwise) on the side the ray came from, and the receiver's
// albedo factor and Schlick parameter (< 0: the mesh object's material gives it).
struct MeshSurface {
    vec3 nOut;
    vec3 albedo;
    float schlick;
};
MeshSurface meshSurfaceOf(MeshHit h, vec3 d) {
    GpuTriangle tri = meshTriangles[h.triangle];
    GpuTriangleShading s = meshShading[h.triangle];
    vec3 ng = normalize(cross(tri.e1, tri.e2));
    if (dot(ng, d) > 0.0) ng = -ng;
    float w0 = 1.0 - h.bary.x - h.bary.y;
    vec3 n = ng;
    if ((tri.flags & MESH_SMOOTH) != 0u) {
        vec3 ns = w0 * s.n0.xyz + h.bary.x * s.n1.xyz + h.bary.y * s.n2.xyz;
        if (dot(ns, ns) > 1e-12) {
            ns = normalize(ns);
            n = dot(ns, ng) < 0.0 ? -ns : ns;  // on the side the ray met
        }
    }
    vec2 uv = w0 * vec2(s.n0.w, s.uvV.x) + h.bary.x * vec2(s.n1.w, s.uvV.y) + h.bary.y * vec2(s.n2.w, s.uvV.z);
    MeshSurface m;
    m.nOut = n;
    m.albedo = meshBaseColor(tri.meshMaterial, uv);
    m.schlick = meshMaterials[tri.meshMaterial].schlick;
    return m;
}

// The surface of the last mesh crossing found on this invocation's ray (meshCrossing sets it):
// the shading of that crossing reads it.
MeshSurface meshHitSurface;

#endif
