// Checks of a scene model built by an embedding program rather than parsed from a file: the same
// limits the scene language enforces, so that the renderers never see what the shaders cannot
// take (and a host program gets an exception, not a crash).
#include <caustica/pack.hpp>

#include <cmath>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace caustica {
namespace {

[[noreturn]] void fail(const std::string& what) { throw std::invalid_argument("scene model: " + what); }

bool finite(double v) { return std::isfinite(v) && std::abs(v) <= kMaxMagnitude; }
bool finite(const glm::dvec3& v) { return finite(v.x) && finite(v.y) && finite(v.z); }

void checkRange(const std::string& name, double v, double lo, double hi, bool loOpen = false) {
    if (!finite(v) || (loOpen ? v <= lo : v < lo) || v > hi)
        fail(fmt::format("{} must be in {}{}, {}], got {}", name, loOpen ? '(' : '[', lo, hi, v));
}

void checkColour(const std::string& name, const glm::dvec3& c, double hi) {
    for (int i = 0; i < 3; ++i) checkRange(fmt::format("{}[{}]", name, i), c[i], 0.0, hi);
}

void checkQuadric(const std::string& name, const Quadric& q) {
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (!finite(q.m[i][j])) fail(fmt::format("{} has a non-finite or too large coefficient", name));
}

void checkNode(const std::string& name, const Node& node, int depth) {
    if (depth > 64) fail(name + " is nested too deeply");
    if (node.op == NodeOp::Shape) {
        checkQuadric(name + " shape", node.shape.q);
        for (std::size_t k = 0; k < node.shape.perturbations.size(); ++k) {
            const auto& p = node.shape.perturbations[k];
            const std::string pn = fmt::format("{} perturbation {}", name, k);
            if (!finite(p.factor)) fail(pn + " has a non-finite form factor");
            checkQuadric(pn, p.q);
        }
        if (node.shape.bounded && (!finite(node.shape.boxMin) || !finite(node.shape.boxMax)))
            fail(name + " has a non-finite box");
        return;
    }
    if (node.op != NodeOp::Union && node.op != NodeOp::Intersect && node.op != NodeOp::Subtract)
        fail(name + " has an unknown tree operation");
    if (node.children.empty()) fail(name + " has a tree operation without operands");
    for (std::size_t i = 0; i < node.children.size(); ++i)
        checkNode(fmt::format("{}.{}", name, i), node.children[i], depth + 1);
}

bool finite(const glm::vec3& v) { return finite(double(v.x)) && finite(double(v.y)) && finite(double(v.z)); }

void checkMesh(const Scene& s, const Mesh& mesh) {
    const std::string name = fmt::format("mesh '{}'", mesh.name);
    if (mesh.material >= 0 &&
        (std::size_t(mesh.material) >= s.materials.size() || s.materials[std::size_t(mesh.material)].transparent))
        fail(fmt::format("{} names material {}, which is not an opaque material of the scene", name, mesh.material));
    if (mesh.material < -1) fail(fmt::format("{} names material {}", name, mesh.material));
    if (!mesh.model) fail(name + " has no model loaded");
    const TriangleMesh& m = *mesh.model;
    if (m.materials.empty() && !m.triangles.empty()) fail(name + " has triangles but no material");
    for (std::size_t k = 0; k < m.triangles.size(); ++k) {
        const MeshTriangle& t = m.triangles[k];
        for (int v = 0; v < 3; ++v)
            if (!finite(t.position[std::size_t(v)]) || (t.smooth && !finite(t.normal[std::size_t(v)])) ||
                !std::isfinite(t.uv[std::size_t(v)].x) || !std::isfinite(t.uv[std::size_t(v)].y))
                fail(fmt::format("{} triangle {} has a non-finite or too large vertex", name, k));
        if (t.material >= m.materials.size())
            fail(fmt::format("{} triangle {} names material {}, the model has {}", name, k, t.material, m.materials.size()));
    }
    for (std::size_t k = 0; k < m.materials.size(); ++k) {
        const MeshMaterial& mm = m.materials[k];
        const std::string mn = fmt::format("{} material {}", name, k);
        checkColour(mn + " base colour", mm.baseColor, 1.0);
        checkRange(mn + " metallic", mm.metallic, 0.0, 1.0);
        checkRange(mn + " roughness", mm.roughness, 0.0, 1.0);
        if (mm.texture >= int(m.textures.size()) || mm.texture < -1)
            fail(fmt::format("{} names texture {}, the model has {}", mn, mm.texture, m.textures.size()));
    }
    for (std::size_t k = 0; k < m.textures.size(); ++k) {
        const MeshTexture& t = m.textures[k];
        if (t.width < 1 || t.height < 1 || t.rgba.size() != std::size_t(t.width) * std::size_t(t.height) * 4)
            fail(fmt::format("{} texture {} is {}x{} with {} bytes (4 per texel needed)", name, k, t.width, t.height,
                             t.rgba.size()));
    }
}

}  // namespace

void checkSceneModel(const Scene& s) {
    const RenderSettings& r = s.render;
    // The upper bound of the image size is the device's (checkResources names the setting).
    if (r.width < 1) fail(fmt::format("render.width must be positive, got {}", r.width));
    if (r.height < 1) fail(fmt::format("render.height must be positive, got {}", r.height));
    if (r.slices < 1 || r.slices > kMaxSlices) fail(fmt::format("render.slices must be 1..{}, got {}", kMaxSlices, r.slices));
    checkRange("render.filter", r.filter, 0.0, kMaxFilter);
    checkRange("render.lightScale", r.lightScale, 0.0, kMaxLightScale, true);
    checkRange("render.maxGain", r.maxGain, 0.0, kMaxGain, true);

    const Camera& c = s.camera;
    if (!finite(c.eye) || !finite(c.target) || !finite(c.up)) fail("camera has a non-finite vector");
    checkRange("camera.fov", c.fov, 0.0, 180.0, true);
    if (c.fov >= 180.0) fail("camera.fov must be below 180");
    const glm::dvec3 view = c.target - c.eye;
    if (glm::length(view) <= 0.0) fail("camera.eye and camera.target are the same point");
    const glm::dvec3 forward = glm::normalize(view);
    if (glm::length(c.up) <= 0.0 || glm::length(glm::cross(forward, glm::normalize(c.up))) < 1e-9)
        fail("camera.up is zero or parallel to the view direction");
    const glm::dvec3 right = glm::normalize(glm::cross(forward, c.up));
    const glm::dvec3 up = glm::cross(right, forward);

    // No light is allowed here (the environment alone lights the scene); the language asks for one.
    if (s.lights.size() > std::size_t(kMaxLights)) fail(fmt::format("at most {} lights, got {}", kMaxLights, s.lights.size()));
    for (std::size_t i = 0; i < s.lights.size(); ++i) {
        const Light& l = s.lights[i];
        const std::string name = fmt::format("light {}", i);
        if (!finite(l.direction) || glm::length(l.direction) <= 0.0) fail(name + " has no direction");
        checkColour(name + " irradiance", l.irradiance, kMaxMagnitude);
        glm::dvec3 d = glm::normalize(l.direction);
        if (l.frame == LightFrame::Camera) d = right * d.x + up * d.y + forward * d.z;
        const double along = glm::dot(d, forward);
        if (!(along > 1e-12))
            fail(fmt::format("{} does not travel away from the camera (dot(direction, forward) = {:.3g}); the plane "
                             "sweep needs light from the viewer's hemisphere",
                             name, along));
    }
    checkColour("environment", s.environment, kMaxMagnitude);
    if (!finite(s.bounds.min) || !finite(s.bounds.max)) fail("bounds are not finite");
    for (int i = 0; i < 3; ++i)
        if (!(s.bounds.min[i] < s.bounds.max[i])) fail("bounds.min must be below bounds.max on every axis");
    if (!finite(glm::length(s.bounds.max - s.bounds.min))) fail("bounds are too large");

    for (std::size_t i = 0; i < s.materials.size(); ++i) {
        const Material& m = s.materials[i];
        const std::string name = fmt::format("material '{}'", m.name);
        if (m.transparent) {
            checkRange(name + " ior", m.ior, 0.0, kMaxMagnitude, true);
            checkColour(name + " absorption", m.absorption, kMaxMagnitude);
            checkColour(name + " scattering", m.scattering, kMaxMagnitude);
            checkColour(name + " emission", m.emission, kMaxMagnitude);
            if (!(m.phase > -1.0 && m.phase < 1.0)) fail(fmt::format("{} phase must be in (-1, 1), got {}", name, m.phase));
        } else {
            checkColour(name + " albedo", m.albedo, 1.0);
            checkRange(name + " schlick", m.schlick, 0.0, 1.0);
            if (m.coat != 0.0) checkRange(name + " coat", m.coat, 1.0, 3.0, true);
            if (m.subsurface && m.coat == 0.0) fail(name + " has subsurface but no coat");
            checkColour(name + " metal", m.metal, 1.0);
            if (m.scattering != glm::dvec3(0.0) || m.emission != glm::dvec3(0.0) || m.phase != 0.0)
                fail(name + " is opaque and has a medium (scattering, phase or emission)");
        }
        if (m.transparent && m.metal != glm::dvec3(0.0)) fail(name + " is transparent and a metal");
        if (m.transparent && (m.coat != 0.0 || m.subsurface)) fail(name + " is transparent and has a coat");
        if (m.transfer.given() && !m.transparent) fail(name + " is opaque and has a transfer function");
        for (int k = 0; k < kTransferKeys; ++k) {
            const auto& points = m.transfer.keys[std::size_t(k)];
            const std::string key = fmt::format("{} transfer {}", name, transferKeyName(TransferKey(k)));
            if (points.size() > std::size_t(kMaxTransferPoints))
                fail(fmt::format("{} has {} points, at most {}", key, points.size(), kMaxTransferPoints));
            for (std::size_t p = 0; p < points.size(); ++p) {
                checkRange(key + " at", points[p].at, -kMaxMagnitude, kMaxMagnitude);
                if (p > 0 && !(points[p].at > points[p - 1].at)) fail(key + " points are not in increasing 'at'");
                if (TransferKey(k) == TransferKey::Ior) checkRange(key, points[p].value.x, 0.0, kMaxMagnitude, true);
                else checkColour(key, points[p].value, kMaxMagnitude);
            }
        }
        checkRange(name + " roughness", m.roughness, 0.0, 1.0, true);
    }
    for (std::size_t i = 0; i < s.objects.size(); ++i) {
        const Object& o = s.objects[i];
        const std::string name = fmt::format("object '{}'", o.name);
        if (o.material < 0 || std::size_t(o.material) >= s.materials.size())
            fail(fmt::format("{} names material {}, but the scene has {}", name, o.material, s.materials.size()));
        checkNode(name, o.root, 0);
    }
    for (std::size_t i = 0; i < s.meshes.size(); ++i) checkMesh(s, s.meshes[i]);
}

}  // namespace caustica
