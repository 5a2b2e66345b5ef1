// Scene model -> std430 buffers, and the per-frame parameters of a sweep.
#include <caustica/pack.hpp>

#include <algorithm>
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
            Box box = node.shape.bounded ? Box{node.shape.boxMin, node.shape.boxMax} : sceneBox_;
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
            out_.nodes.push_back({gpu::uvec4(opcode, 0, 0, 0)});
        }
        return {box, need};
    }

    const Box& sceneBox() const { return sceneBox_; }

private:
    void pushShape(const Shape& shape) {
        gpu::GpuShape s{};
        s.q = toGpu(shape.q);
        s.info = gpu::uvec4(std::uint32_t(out_.perturbations.size()), std::uint32_t(shape.perturbations.size()),
                            std::uint32_t(shape.kind), 0u);
        for (const auto& p : shape.perturbations)
            out_.perturbations.push_back({toGpu(p.q), gpu::vec4(float(p.factor), 0, 0, 0)});
        out_.nodes.push_back({gpu::uvec4(gpu::NODE_SHAPE, std::uint32_t(out_.shapes.size()), 0, 0)});
        out_.shapes.push_back(s);
    }

    const Scene& scene_;
    PackedScene& out_;
    Box sceneBox_;
};

}  // namespace

PackedScene packScene(const Scene& scene) {
    PackedScene out;
    for (const auto& m : scene.materials) {
        gpu::GpuMaterial g{};
        g.absorption = gpu::vec4(glm::vec3(m.transparent ? m.absorption : glm::dvec3(0.0)),
                                 m.transparent ? float(m.ior) : 0.0f);
        g.albedo = gpu::vec4(glm::vec3(m.albedo), float(m.schlick));
        g.surface = gpu::vec4(float(m.roughness), 0, 0, 0);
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
        g.info = gpu::uvec4(first, std::uint32_t(out.nodes.size()) - first, std::uint32_t(object.material), 0u);
        if (box.empty()) {  // nothing of it lies inside the bounds: a box no point is in
            g.boxMin = gpu::vec4(1, 1, 1, 0);
            g.boxMax = gpu::vec4(-1, -1, -1, 0);
        } else {
            g.boxMin = gpu::vec4(glm::vec3(box.min), 0);
            g.boxMax = gpu::vec4(glm::vec3(box.max), 0);
        }
        out.objects.push_back(g);
    }
    return out;
}

int lightGridSize(int imageSize, double lightScale) {
    return std::max(1, int(std::lround(double(imageSize) * lightScale)));
}

gpu::FrameParams makeFrameParams(const Scene& scene) {
    gpu::FrameParams f{};
    const Camera& cam = scene.camera;
    const glm::dvec3 forward = glm::normalize(cam.target - cam.eye);
    const glm::dvec3 right = glm::normalize(glm::cross(forward, cam.up));
    const glm::dvec3 up = glm::cross(right, forward);
    const int width = scene.render.width, height = scene.render.height;
    const double tanHalf = std::tan(glm::radians(cam.fov) * 0.5);
    f.eye = gpu::vec4(glm::vec3(cam.eye), float(tanHalf));
    f.right = gpu::vec4(glm::vec3(right), float(double(width) / double(height)));
    f.up = gpu::vec4(glm::vec3(up), 0);
    f.forward = gpu::vec4(glm::vec3(forward), 0);
    f.environment = gpu::vec4(glm::vec3(scene.environment), 0);
    f.boundsMin = gpu::vec4(glm::vec3(scene.bounds.min), 0);
    f.boundsMax = gpu::vec4(glm::vec3(scene.bounds.max), 0);

    // Camera-space extent of the bounds: depth range of the planes and the light grid.
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
    for (int i = 0; i < 8; ++i) {
        const glm::dvec3 c((i & 1) ? scene.bounds.max.x : scene.bounds.min.x,
                           (i & 2) ? scene.bounds.max.y : scene.bounds.min.y,
                           (i & 4) ? scene.bounds.max.z : scene.bounds.min.z);
        const glm::dvec3 d = c - cam.eye;
        const glm::dvec3 cs(glm::dot(d, right), glm::dot(d, up), glm::dot(d, forward));
        lo = glm::min(lo, cs);
        hi = glm::max(hi, cs);
    }
    const double extent = glm::length(scene.bounds.max - scene.bounds.min);
    const double nearest = 1e-4 * extent;  // the planes start just in front of the eye
    const double z0 = std::max(lo.z, nearest);
    const double z1 = std::max(hi.z, z0 + nearest);
    const int slices = std::max(1, scene.render.slices);
    const double spacing = slices > 1 ? (z1 - z0) / double(slices - 1) : (z1 - z0);
    f.sweep = gpu::vec4(float(z0), float(spacing), float(slices), 0.0f);

    // Square light texels over the bounds' camera-space x/y extent: every point of the bounds has
    // light on every plane, so shadows and caustics cast from outside the view do not vanish.
    const double ex = std::max(hi.x - lo.x, 1e-9), ey = std::max(hi.y - lo.y, 1e-9);
    const int longSide = lightGridSize(std::max(width, height), scene.render.lightScale);
    const double texel = std::max(ex, ey) / double(longSide);
    const int lw = std::max(1, int(std::ceil(ex / texel))), lh = std::max(1, int(std::ceil(ey / texel)));
    f.lightGrid = gpu::vec4(float(lo.x + 0.5 * texel), float(lo.y + 0.5 * texel), float(texel), float(texel));
    // The index is smoothed over a band a few planes and texels wide, so that the bend of a light
    // beam at an oblique surface shows in the directions of neighbouring texels (and so in the
    // Jacobian of the back-trace map) instead of happening within one step.
    f.sweep.w = float(1.5 * std::max(spacing, texel));
    f.image = gpu::uvec4(std::uint32_t(width), std::uint32_t(height), std::uint32_t(lw), std::uint32_t(lh));

    f.shading = gpu::vec4(float(scene.render.filter), float(scene.render.maxGain), 12.0f, 0);
    const std::size_t lights = std::min<std::size_t>(scene.lights.size(), gpu::MAX_LIGHTS);
    f.counts = gpu::uvec4(std::uint32_t(scene.objects.size()), std::uint32_t(lights), 0u, 0u);
    for (std::size_t i = 0; i < lights; ++i) {
        const Light& l = scene.lights[i];
        glm::dvec3 d = l.frame == LightFrame::Camera ? right * l.direction.x + up * l.direction.y + forward * l.direction.z
                                                     : l.direction;
        d = glm::normalize(d);
        f.lights[i].direction = gpu::vec4(glm::vec3(d), 0);
        f.lights[i].irradiance = gpu::vec4(glm::vec3(l.irradiance), 0);
    }
    return f;
}

}  // namespace caustica
