// Scene model -> std430 buffers, and the per-frame parameters of a sweep.
#include <caustica/pack.hpp>

#include <caustica/mesh_bvh.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

namespace caustica {
namespace {

struct Box {
    glm::dvec3 min{std::numeric_limits<double>::infinity()};
    glm::dvec3 max{-std::numeric_limits<double>::infinity()};
    bool empty() const { return min.x > max.x || min.y > max.y || min.z > max.z; }
};

Box unite(const Box& a, const Box& b) { return {glm::min(a.min, b.min), glm::max(a.max, b.max)}; }
Box intersectBoxes(const Box& a, const Box& b) { return {glm::max(a.min, b.min), glm::min(a.max, b.max)}; }

gpu::mat4 toGpu(const Quadric& q) { return gpu::mat4(q.m); }

class Packer {
public:
    Packer(const Scene& scene, PackedScene& out) : scene_(scene), out_(out) {
        sceneBox_ = {scene.bounds.min, scene.bounds.max};
    }

    // Appends the postfix program of `node`; returns the box of its inside and the stack depth
    // the program needs.
    std::pair<Box, int> emit(const Node& node, int depth) {
        if (depth > 64) throw std::invalid_argument("object tree is too deep to pack");
        if (node.op == NodeOp::Shape) {
            pushShape(node.shape);
            Box box = node.shape.bounded ? Box{node.shape.boxMin, node.shape.boxMax} : clippedBox(node.shape.q);
            return {box, 1};
        }
        if (node.children.empty()) throw std::invalid_argument("object tree node without children");
        auto [box, need] = emit(node.children[0], depth + 1);
        const std::uint32_t opcode = node.op == NodeOp::Union       ? gpu::NODE_UNION
                                     : node.op == NodeOp::Intersect ? gpu::NODE_INTERSECT
                                                                    : gpu::NODE_SUBTRACT;
        for (std::size_t i = 1; i < node.children.size(); ++i) {
            auto [childBox, childNeed] = emit(node.children[i], depth + 1);
            need = std::max(need, 1 + childNeed);
            if (node.op == NodeOp::Union) box = unite(box, childBox);
            if (node.op == NodeOp::Intersect) box = intersectBoxes(box, childBox);
            gpu::GpuNode combine{};
            combine.opcode = opcode;
            out_.nodes.push_back(combine);
        }
        return {box, need};
    }

    const Box& sceneBox() const { return sceneBox_; }

private:
    // The box of an unbounded shape's inside within the bounds. For a half-space (a plane, F
    // linear) that is the box of the bounds' corners inside and of its edges' crossings with the
    // plane, grown by a hair so that single-precision evaluation at the face stays inside: a floor
    // becomes a thin slab, and the planes and pixels that only see empty space above it can be
    // skipped. Other unbounded quadrics keep the whole bounds.
    Box clippedBox(const Quadric& q) const {
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r)
                if (q.m[c][r] != 0.0) return sceneBox_;
        auto F = [&q](const glm::dvec3& x) {
            const glm::dvec4 h(x, 1.0);
            return glm::dot(h, q.m * h);
        };
        std::array<glm::dvec3, 8> corner;
        std::array<double, 8> value;
        for (int i = 0; i < 8; ++i) {
            corner[std::size_t(i)] = {(i & 1) ? sceneBox_.max.x : sceneBox_.min.x, (i & 2) ? sceneBox_.max.y : sceneBox_.min.y,
                                      (i & 4) ? sceneBox_.max.z : sceneBox_.min.z};
            value[std::size_t(i)] = F(corner[std::size_t(i)]);
        }
        Box box;
        auto add = [&box](const glm::dvec3& p) { box = {glm::min(box.min, p), glm::max(box.max, p)}; };
        for (int a = 0; a < 8; ++a) {
            if (value[std::size_t(a)] >= 0.0) add(corner[std::size_t(a)]);
            for (int bit = 1; bit < 8; bit <<= 1) {
                if (a & bit) continue;
                const double fa = value[std::size_t(a)], fb = value[std::size_t(a | bit)];
                if ((fa < 0.0) == (fb < 0.0)) continue;
                const double t = fa / (fa - fb);
                add(glm::mix(corner[std::size_t(a)], corner[std::size_t(a | bit)], t));
            }
        }
        if (box.empty()) return box;
        const double hair = 1e-5 * glm::length(sceneBox_.max - sceneBox_.min);
        return intersectBoxes({box.min - hair, box.max + hair}, sceneBox_);
    }

    void pushShape(const Shape& shape) {
        gpu::GpuShape s{};
        s.q = toGpu(shape.q);
        s.firstPerturbation = std::uint32_t(out_.perturbations.size());
        s.perturbationCount = std::uint32_t(shape.perturbations.size());
        s.kind = std::uint32_t(shape.kind);
        for (const auto& p : shape.perturbations) {
            gpu::GpuPerturbation g{};
            g.q = toGpu(p.q);
            g.factor = float(p.factor);
            out_.perturbations.push_back(g);
        }
        gpu::GpuNode node{};
        node.opcode = gpu::NODE_SHAPE;
        node.shape = std::uint32_t(out_.shapes.size());
        out_.nodes.push_back(node);
        out_.shapes.push_back(s);
    }

    const Scene& scene_;
    PackedScene& out_;
    Box sceneBox_;
};

// The scene's meshes: one object each after the functional ones (its box within the bounds, a
// receiver slot, a material: the scene's one, or a white one whose albedo and Schlick parameter
// the triangles' glTF materials give), and every triangle in one hierarchy.
static_assert(kMaxBvhDepth - 1 <= gpu::MESH_TRAVERSAL_STACK, "the shaders' traversal stack holds the deepest hierarchy");

void packMeshes(const Scene& scene, const Box& sceneBox, PackedScene& out, MeshBvhCache* cache) {
    std::vector<std::array<glm::vec3, 3>> corners;
    std::vector<gpu::GpuTriangle> triangles;
    std::vector<gpu::GpuTriangleShading> shading;
    for (const Mesh& mesh : scene.meshes) {
        if (!mesh.model) throw std::invalid_argument(fmt::format("mesh '{}' has no model loaded", mesh.name));
        const TriangleMesh& model = *mesh.model;
        const auto object = std::uint32_t(out.objects.size());
        const auto firstMaterial = std::uint32_t(out.meshMaterials.size());
        const bool own = mesh.material < 0;
        if (!own && (std::size_t(mesh.material) >= scene.materials.size() || scene.materials[std::size_t(mesh.material)].transparent))
            throw std::invalid_argument(fmt::format("mesh '{}' needs an opaque scene material", mesh.name));
        for (const MeshMaterial& m : model.materials) {
            gpu::GpuMeshMaterial g{};
            g.baseColor = own ? glm::vec3(m.baseColor) : glm::vec3(1.0f);
            g.schlick = own ? float(schlickOfGltf(m.metallic, m.roughness)) : -1.0f;
            if (own && m.texture >= 0 && std::size_t(m.texture) < model.textures.size()) {
                const MeshTexture& t = model.textures[std::size_t(m.texture)];
                if (t.width > 0 && t.height > 0 && t.rgba.size() >= std::size_t(t.width) * std::size_t(t.height) * 4) {
                    g.textureOffset = std::uint32_t(out.meshTexels.size());
                    g.textureWidth = std::uint32_t(t.width);
                    g.textureHeight = std::uint32_t(t.height);
                    for (std::size_t i = 0; i < std::size_t(t.width) * std::size_t(t.height); ++i)
                        out.meshTexels.push_back(std::uint32_t(t.rgba[4 * i]) | std::uint32_t(t.rgba[4 * i + 1]) << 8 |
                                                 std::uint32_t(t.rgba[4 * i + 2]) << 16 | std::uint32_t(t.rgba[4 * i + 3]) << 24);
                }
            }
            out.meshMaterials.push_back(g);
        }
        if (out.meshMaterials.size() == firstMaterial) out.meshMaterials.push_back({glm::vec3(1.0f), own ? 1.0f : -1.0f, 0, 0, 0, 0});
        const auto materialCount = std::uint32_t(out.meshMaterials.size()) - firstMaterial;
        for (const MeshTriangle& t : model.triangles) {
            corners.push_back(t.position);
            gpu::GpuTriangle g{};
            g.p0 = t.position[0];
            g.object = object;
            g.e1 = t.position[1] - t.position[0];
            g.meshMaterial = firstMaterial + std::min(t.material, materialCount - 1);
            g.e2 = t.position[2] - t.position[0];
            g.flags = t.smooth ? gpu::MESH_SMOOTH : 0u;
            triangles.push_back(g);
            gpu::GpuTriangleShading s{};
            s.n0 = gpu::vec4(t.normal[0], t.uv[0].x);
            s.n1 = gpu::vec4(t.normal[1], t.uv[1].x);
            s.n2 = gpu::vec4(t.normal[2], t.uv[2].x);
            s.uvV = gpu::vec4(t.uv[0].y, t.uv[1].y, t.uv[2].y, 0.0f);
            shading.push_back(s);
        }
        // Its material: the scene's, or a white receiver the triangles colour (Schlick's parameter
        // of its first glTF material where a lookup of the plane's light has no triangle to ask).
        gpu::GpuObject g{};
        if (own) {
            gpu::GpuMaterial m{};
            m.albedo = glm::vec3(1.0f);
            m.schlick = out.meshMaterials[firstMaterial].schlick;
            m.roughness = 0.3f;
            g.material = std::uint32_t(out.materials.size());
            out.materials.push_back(m);
        } else {
            g.material = std::uint32_t(mesh.material);
        }
        Box box;
        for (const MeshTriangle& t : model.triangles)
            for (const glm::vec3& p : t.position) box = {glm::min(box.min, glm::dvec3(p)), glm::max(box.max, glm::dvec3(p))};
        const double hair = 1e-5 * glm::length(sceneBox.max - sceneBox.min);
        box = intersectBoxes({box.min - hair, box.max + hair}, sceneBox);
        if (box.empty()) {
            g.boxMin = gpu::vec4(1, 1, 1, 0);
            g.boxMax = gpu::vec4(-1, -1, -1, 0);
        } else {
            g.boxMin = gpu::vec4(glm::vec3(box.min), 0);
            g.boxMax = gpu::vec4(glm::vec3(box.max), 0);
            if (out.receiverSlots < gpu::MAX_RECEIVER_SLOTS) g.receiverSlot = ++out.receiverSlots;
        }
        out.objects.push_back(g);
    }
    if (triangles.empty()) return;
    std::vector<std::shared_ptr<const TriangleMesh>> models;
    for (const Mesh& mesh : scene.meshes) models.push_back(mesh.model);
    std::shared_ptr<const MeshBvh> bvh;
    if (cache && cache->bvh && cache->models == models) {
        bvh = cache->bvh;
    } else {
        bvh = std::make_shared<const MeshBvh>(buildMeshBvh(corners));
        out.bvhBuildSeconds = bvh->buildSeconds;
        if (cache) *cache = {std::move(models), bvh};
    }
    out.meshNodes = bvh->nodes;
    out.meshTriangles.reserve(triangles.size());
    out.meshShading.reserve(triangles.size());
    for (std::uint32_t i : bvh->triangleOrder) {
        out.meshTriangles.push_back(triangles[i]);
        out.meshShading.push_back(shading[i]);
    }
}

}  // namespace

PackedScene packScene(const Scene& scene, MeshBvhCache* cache) {
    checkSceneModel(scene);
    PackedScene out;
    for (const auto& m : scene.materials) {
        gpu::GpuMaterial g{};
        g.absorption = glm::vec3(m.transparent ? m.absorption : glm::dvec3(0.0));
        g.ior = m.transparent ? float(m.ior) : 0.0f;
        g.albedo = glm::vec3(m.albedo);
        g.schlick = float(m.schlick);
        g.roughness = float(m.roughness);
        g.coat = m.transparent ? 0.0f : float(m.coat);
        g.subsurface = !m.transparent && m.subsurface ? 1.0f : 0.0f;
        g.metal = m.transparent ? glm::vec3(0.0f) : glm::vec3(m.metal);
        g.scattering = glm::vec3(m.transparent ? m.scattering : glm::dvec3(0.0));
        g.phase = m.transparent ? float(m.phase) : 0.0f;
        g.emission = glm::vec3(m.transparent ? m.emission : glm::dvec3(0.0));
        if (m.transparent && m.transfer.given()) {
            // The surface's index (Fresnel, Snell's law) is the transfer function's at F' = 0.
            g.ior = float(evaluateTransfer(m.transfer.points(TransferKey::Ior), 0.0, glm::dvec3(m.ior)).x);
            g.transfer = 1u + std::uint32_t(out.transfer.size());
            auto count = [&](TransferKey k) { return float(m.transfer.points(k).size()); };
            out.transfer.push_back({glm::vec3(count(TransferKey::Ior), count(TransferKey::Absorption),
                                              count(TransferKey::Scattering)),
                                    count(TransferKey::Emission)});
            for (const auto& points : m.transfer.keys)
                for (const TransferPoint& p : points) out.transfer.push_back({glm::vec3(p.value), float(p.at)});
        }
        out.materials.push_back(g);
    }
    Packer packer(scene, out);
    for (const auto& object : scene.objects) {
        if (object.material < 0 || std::size_t(object.material) >= scene.materials.size())
            throw std::invalid_argument(fmt::format("object '{}' has no valid material", object.name));
        const auto first = std::uint32_t(out.nodes.size());
        auto [box, need] = packer.emit(object.root, 0);
        if (need > int(gpu::CSG_STACK))
            throw std::invalid_argument(fmt::format(
                "object '{}' needs a stack of {} to evaluate, the shader has {}: flatten its tree", object.name,
                need, gpu::CSG_STACK));
        box = intersectBoxes(box, packer.sceneBox());
        gpu::GpuObject g{};
        g.firstNode = first;
        g.nodeCount = std::uint32_t(out.nodes.size()) - first;
        g.material = std::uint32_t(object.material);
        if (box.empty()) {  // nothing of it lies inside the bounds: a box no point is in
            g.boxMin = gpu::vec4(1, 1, 1, 0);
            g.boxMax = gpu::vec4(-1, -1, -1, 0);
        } else {
            g.boxMin = gpu::vec4(glm::vec3(box.min), 0);
            g.boxMax = gpu::vec4(glm::vec3(box.max), 0);
            if (!scene.materials[std::size_t(object.material)].transparent && out.receiverSlots < gpu::MAX_RECEIVER_SLOTS)
                g.receiverSlot = ++out.receiverSlots;
        }
        out.objects.push_back(g);
    }
    out.fieldObjects = std::uint32_t(out.objects.size());
    packMeshes(scene, packer.sceneBox(), out, cache);
    return out;
}

double schlickOfGltf(double metallic, double roughness) {
    const double m = std::clamp(metallic, 0.0, 1.0), r = std::clamp(roughness, 0.0, 1.0);
    return std::clamp((1.0 - m) + m * r * r * r * r, 1e-3, 1.0);
}

CameraCorners cameraSpaceCorners(const glm::dvec3& boundsMin, const glm::dvec3& boundsMax, const glm::dvec3& eye,
                                 const glm::dvec3& right, const glm::dvec3& up, const glm::dvec3& forward) {
    CameraCorners corners;
    for (int i = 0; i < 8; ++i) {
        const glm::dvec3 c((i & 1) ? boundsMax.x : boundsMin.x, (i & 2) ? boundsMax.y : boundsMin.y,
                           (i & 4) ? boundsMax.z : boundsMin.z);
        const glm::dvec3 d = c - eye;
        corners[std::size_t(i)] = {glm::dot(d, right), glm::dot(d, up), glm::dot(d, forward)};
    }
    return corners;
}

bool crossSectionBox(const CameraCorners& corners, double z, glm::dvec2& lo, glm::dvec2& hi) {
    bool any = false;
    for (int a = 0; a < 8; ++a) {
        for (int bit = 1; bit < 8; bit <<= 1) {
            if (a & bit) continue;
            const glm::dvec3& p = corners[std::size_t(a)];
            const glm::dvec3& q = corners[std::size_t(a | bit)];
            const double dz = q.z - p.z;
            double t;
            if (std::abs(dz) < 1e-12) {
                if (std::abs(p.z - z) > 1e-9) continue;
                t = 0.0;
            } else {
                t = (z - p.z) / dz;
                if (t < 0.0 || t > 1.0) continue;
            }
            const glm::dvec2 x = glm::dvec2(p) + t * (glm::dvec2(q) - glm::dvec2(p));
            lo = any ? glm::min(lo, x) : x;
            hi = any ? glm::max(hi, x) : x;
            any = true;
        }
    }
    return any;
}

int lightGridSize(int imageSize, double lightScale) {
    return std::max(kMinLightGridSize, int(std::lround(double(imageSize) * lightScale)));
}

namespace {

// The most surfaces one shape can put on a ray (sign changes of F'), whether the sweep's search
// (crossing.glsl) holds all of its perturbations, and whether it has none, over the shapes of a
// tree.
void countCrossings(const Node& node, std::uint32_t& crossings, bool& solvable, bool& plain) {
    if (node.op == NodeOp::Shape) {
        const std::size_t n = node.shape.perturbations.size();
        // A quadric has two roots; with n perturbations F' is a polynomial of degree <= 6 on each
        // of the <= 2n + 1 pieces between the perturbations' own roots.
        crossings += n == 0 ? 2u : std::uint32_t(6 * (2 * n + 1));
        solvable = solvable && n <= std::size_t(gpu::SWEEP_SOLVED_PERTURBATIONS);
        plain = plain && n == 0;
        return;
    }
    for (const Node& child : node.children) countCrossings(child, crossings, solvable, plain);
}

}  // namespace

gpu::FrameParams makeFrameParams(const Scene& scene) {
    gpu::FrameParams f{};
    const Camera& cam = scene.camera;
    const glm::dvec3 forward = glm::normalize(cam.target - cam.eye);
    const glm::dvec3 right = glm::normalize(glm::cross(forward, cam.up));
    const glm::dvec3 up = glm::cross(right, forward);
    const int width = scene.render.width, height = scene.render.height;
    const double tanHalf = std::tan(glm::radians(cam.fov) * 0.5);
    f.eye = glm::vec3(cam.eye);
    f.tanHalfFov = float(tanHalf);
    f.right = glm::vec3(right);
    f.aspect = float(double(width) / double(height));
    f.up = glm::vec3(up);
    f.forward = glm::vec3(forward);
    f.environment = glm::vec3(scene.environment);
    f.boundsMin = glm::vec3(scene.bounds.min);
    f.boundsMax = glm::vec3(scene.bounds.max);

    // Camera-space extent of the bounds: depth range of the planes and the light grid.
    const CameraCorners corners = cameraSpaceCorners(scene.bounds.min, scene.bounds.max, cam.eye, right, up, forward);
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
    for (const glm::dvec3& c : corners) {
        lo = glm::min(lo, c);
        hi = glm::max(hi, c);
    }
    const double extent = glm::length(scene.bounds.max - scene.bounds.min);
    // The planes cover the whole depth range of the bounds, behind the eye too when the camera is
    // inside them: light that reaches the view has crossed what lies behind the camera (a camera
    // inside a glass block sees light that entered the block's far side). View rays start at the
    // eye and wait for the planes in front of it.
    const double nearest = 1e-4 * extent;
    const double z0 = lo.z;
    const double z1 = std::max(hi.z, std::max(z0, 0.0) + nearest);
    const int slices = std::max(1, scene.render.slices);
    const double spacing = slices > 1 ? (z1 - z0) / double(slices - 1) : (z1 - z0);
    f.firstPlaneDepth = float(z0);
    f.planeSpacing = float(spacing);
    f.planeCount = float(slices);

    auto crossSection = [&](double z, glm::dvec2& lo2, glm::dvec2& hi2) { return crossSectionBox(corners, z, lo2, hi2); };

    // One grid per light, sheared along the light so that unrefracted light keeps its texel from
    // plane to plane; each covers the union over the planes of the bounds' cross-section, so that
    // shadows and caustics cast from outside the view do not vanish. Texels are square and shared.
    const std::size_t lights = std::min<std::size_t>(scene.lights.size(), gpu::MAX_LIGHTS);
    double widestSection = 0.0;  // the long side of the bounds' widest cross-section with a plane
    std::vector<glm::dvec3> dirs(lights);
    std::vector<glm::dvec2> shear(lights), gridLo(lights), gridHi(lights);
    double texel = 0.0;
    const int longSide = lightGridSize(std::max(width, height), scene.render.lightScale);
    for (std::size_t i = 0; i < lights; ++i) {
        const Light& l = scene.lights[i];
        glm::dvec3 d = l.frame == LightFrame::Camera ? right * l.direction.x + up * l.direction.y + forward * l.direction.z
                                                     : l.direction;
        d = glm::normalize(d);
        dirs[i] = d;
        const glm::dvec3 dc(glm::dot(d, right), glm::dot(d, up), glm::dot(d, forward));
        shear[i] = dc.z > 1e-9 ? glm::dvec2(dc.x, dc.y) * (spacing / dc.z) : glm::dvec2(0.0);
        bool any = false;
        for (int j = 0; j < slices; ++j) {
            glm::dvec2 a, b;
            if (!crossSection(z0 + spacing * j, a, b)) continue;
            widestSection = std::max({widestSection, b.x - a.x, b.y - a.y});
            a -= double(j) * shear[i];
            b -= double(j) * shear[i];
            gridLo[i] = any ? glm::min(gridLo[i], a) : a;
            gridHi[i] = any ? glm::max(gridHi[i], b) : b;
            any = true;
        }
        if (!any) {
            gridLo[i] = glm::dvec2(lo);
            gridHi[i] = glm::dvec2(hi);
        }
        const glm::dvec2 ext = glm::max(gridHi[i] - gridLo[i], glm::dvec2(1e-9));
        texel = std::max(texel, std::max(ext.x, ext.y) / double(longSide));
    }
    if (texel <= 0.0) texel = std::max(hi.x - lo.x, hi.y - lo.y) / double(std::max(width, height));
    int lw = 1, lh = 1;
    for (std::size_t i = 0; i < lights; ++i) {
        const glm::dvec2 ext = gridHi[i] - gridLo[i];
        lw = std::max(lw, int(std::ceil(ext.x / texel)) + 1);
        lh = std::max(lh, int(std::ceil(ext.y / texel)) + 1);
    }
    f.lightTexel = glm::vec2(float(texel));
    // The index is smoothed over a band a few planes and texels wide, so that the bend of a light
    // beam at an oblique surface is spread over several steps.
    f.indexSmoothing = float(1.5 * std::max(spacing, texel));
    f.width = std::uint32_t(width);
    f.height = std::uint32_t(height);
    f.lightWidth = std::uint32_t(lw);
    f.lightHeight = std::uint32_t(lh);

    f.filterWidth = float(scene.render.filter);
    f.maxGain = float(scene.render.maxGain);
    f.bisectionSteps = 12.0f;
    setLightTransport(f, scene.render.gather ? LightTransportKind::Gather : LightTransportKind::Forward);
    f.objectCount = std::uint32_t(scene.objects.size() + scene.meshes.size());
    f.fieldObjects = std::uint32_t(scene.objects.size());
    f.lightCount = std::uint32_t(lights);
    // The sweep solves for the crossings (sweep.glsl, solvedCrossings) where its search holds every
    // shape's perturbations; the candidates along a ray are at most every shape's surfaces and
    // each object's box and the bounds, entered and left.
    std::uint32_t candidates = 2u * std::uint32_t(scene.objects.size()) + 2u;
    bool solvable = true, plain = true;
    for (const Object& o : scene.objects) countCrossings(o.root, candidates, solvable, plain);
    f.viewSolvesCrossings = solvable ? 1u : 0u;
    f.crossingCandidates = candidates;
    f.lightSolvesCrossings = plain ? 1u : 0u;
    // The lights deposit on the receivers unless the scene says not to, or the grid is too coarse
    // for the bounds (kMinDepositTexels).
    const bool deposits = scene.render.deposits && widestSection >= kMinDepositTexels * texel;
    for (std::size_t i = 0; i < lights; ++i) {
        f.lights[i].direction = glm::vec3(dirs[i]);
        f.lights[i].deposits = deposits ? 1.0f : 0.0f;
        f.lights[i].irradiance = gpu::vec4(glm::vec3(scene.lights[i].irradiance), 0);
        f.lights[i].gridOrigin = glm::vec2(gridLo[i]);
        f.lights[i].gridShear = glm::vec2(shear[i]);
    }
    return f;
}

LightTransportKind lightTransportOf(const gpu::FrameParams& frame) {
    return frame.transport == float(gpu::LIGHT_GATHER) ? LightTransportKind::Gather : LightTransportKind::Forward;
}

void setLightTransport(gpu::FrameParams& frame, LightTransportKind kind) {
    frame.transport = float(kind == LightTransportKind::Gather ? gpu::LIGHT_GATHER : gpu::LIGHT_SPLAT);
}

}  // namespace caustica
