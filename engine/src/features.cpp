// Features of a validated scene and the specialization constants they give.
#include <caustica/features.hpp>

#include <algorithm>

#include <fmt/format.h>

#include <caustica/vk/pipeline.hpp>
#include <caustica_shared.h>

namespace caustica {

namespace {

void visit(const Node& node, ObjectFeatures& f) {
    switch (node.op) {
    case NodeOp::Shape: {
        const int n = int(node.shape.perturbations.size());
        f.shapes++;
        f.maxPerturbations = std::max(f.maxPerturbations, n);
        f.totalPerturbations += n;
        if (!node.shape.bounded) f.unbounded = true;
        return;
    }
    // An operation packs as a program node only between two or more children (pack.cpp): a
    // tree of one child evaluates as that child.
    case NodeOp::Union: f.hasUnion |= node.children.size() > 1; break;
    case NodeOp::Intersect: f.hasIntersect |= node.children.size() > 1; break;
    case NodeOp::Subtract: f.hasSubtract |= node.children.size() > 1; break;
    }
    for (const Node& child : node.children) visit(child, f);
}

}  // namespace

SceneFeatures deriveFeatures(const Scene& scene) {
    SceneFeatures s;
    for (const Object& object : scene.objects) {
        ObjectFeatures f;
        f.name = object.name;
        visit(object.root, f);
        if (object.material >= 0 && std::size_t(object.material) < scene.materials.size()) {
            const Material& m = scene.materials[std::size_t(object.material)];
            f.transparent = m.transparent;
            f.transfer = m.transparent && m.transfer.given();
            auto anyNonZero = [](const std::vector<TransferPoint>& points, bool ior, double constant) {
                for (const TransferPoint& p : points)
                    if (ior ? p.value.x != constant : p.value != glm::dvec3(0.0)) return true;
                return false;
            };
            f.changesIndex = m.transparent && (m.ior != 1.0 || anyNonZero(m.transfer.points(TransferKey::Ior), true, 1.0));
            f.absorbs = m.transparent && (m.absorption.x != 0.0 || m.absorption.y != 0.0 || m.absorption.z != 0.0 ||
                                          anyNonZero(m.transfer.points(TransferKey::Absorption), false, 0.0));
            f.coated = !m.transparent && m.coat > 1.0;
            f.metal = !m.transparent && m.metal != glm::dvec3(0.0);
            f.scatters = m.transparent && (m.scattering.x != 0.0 || m.scattering.y != 0.0 || m.scattering.z != 0.0 ||
                                           anyNonZero(m.transfer.points(TransferKey::Scattering), false, 0.0));
            f.emits = m.transparent && (m.emission.x != 0.0 || m.emission.y != 0.0 || m.emission.z != 0.0 ||
                                        anyNonZero(m.transfer.points(TransferKey::Emission), false, 0.0));
        }
        s.maxPerturbations = std::max(s.maxPerturbations, f.maxPerturbations);
        s.totalPerturbations += f.totalPerturbations;
        s.hasUnion |= f.hasUnion;
        s.hasIntersect |= f.hasIntersect;
        s.hasSubtract |= f.hasSubtract;
        s.hasTransparent |= f.transparent;
        s.hasRefraction |= f.changesIndex;
        s.hasAbsorption |= f.absorbs;
        s.hasCoated |= f.coated;
        s.hasMetal |= f.metal;
        s.hasScattering |= f.scatters;
        s.hasEmission |= f.emits;
        s.hasTransfer |= f.transfer;
        s.hasOpaque |= !f.transparent;
        s.clipped |= f.unbounded;
        s.objects.push_back(std::move(f));
    }
    s.lights = int(std::min<std::size_t>(scene.lights.size(), gpu::MAX_LIGHTS));
    s.environment = scene.environment.x != 0.0 || scene.environment.y != 0.0 || scene.environment.z != 0.0;
    s.boundsGiven = scene.bounds.given;
    for (const Mesh& mesh : scene.meshes) {
        if (mesh.model) s.meshTriangles += mesh.model->triangles.size();
        if (mesh.material >= 0 && std::size_t(mesh.material) < scene.materials.size())
            s.hasCoated |= scene.materials[std::size_t(mesh.material)].coat > 1.0;
        s.hasOpaque = true;
    }
    return s;
}

vk::SpecConstants specializationConstants(const SceneFeatures& f) {
    vk::SpecConstants c;
    c.set(gpu::SPEC_MAX_PERTURBATIONS, std::uint32_t(f.maxPerturbations));
    c.set(gpu::SPEC_HAS_CSG, f.csg());
    c.set(gpu::SPEC_HAS_TRANSPARENT, f.hasTransparent);
    c.set(gpu::SPEC_HAS_REFRACTION, f.hasRefraction);
    c.set(gpu::SPEC_HAS_ABSORPTION, f.hasAbsorption);
    c.set(gpu::SPEC_LIGHT_COUNT, std::uint32_t(f.lights));
    c.set(gpu::SPEC_HAS_MESHES, f.meshTriangles > 0);
    c.set(gpu::SPEC_HAS_COATED, f.hasCoated);
    c.set(gpu::SPEC_HAS_METAL, f.hasMetal);
    c.set(gpu::SPEC_HAS_SCATTERING, f.hasScattering);
    c.set(gpu::SPEC_HAS_EMISSION, f.hasEmission);
    c.set(gpu::SPEC_HAS_TRANSFER, f.hasTransfer);
    return c;
}

std::string describe(const SceneFeatures& f) {
    std::string ops;
    auto add = [&ops](bool on, const char* name) {
        if (!on) return;
        if (!ops.empty()) ops += ",";
        ops += name;
    };
    add(f.hasUnion, "union");
    add(f.hasIntersect, "intersect");
    add(f.hasSubtract, "subtract");
    return fmt::format("objects={} perturbations<={} csg={} transparent={} refraction={} absorption={} lights={} "
                       "scattering={} emission={} environment={} mesh-triangles={}",
                       f.objects.size(), f.maxPerturbations, ops.empty() ? "none" : ops, f.hasTransparent,
                       f.hasRefraction, f.hasAbsorption, f.lights, f.hasScattering, f.hasEmission, f.environment,
                       f.meshTriangles);
}

}  // namespace caustica
