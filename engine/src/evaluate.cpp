#include <caustica/evaluate.hpp>

#include <caustica_field.h>

#include <stdexcept>
#include <vector>

namespace caustica {
namespace {

bool inBox(const glm::dvec3& p, const glm::dvec3& lo, const glm::dvec3& hi) {
    return glm::all(glm::greaterThanEqual(p, lo)) && glm::all(glm::lessThanEqual(p, hi));
}

// The shared functions pack a field sample as (gradient, value).
FieldSample unpack(const glm::dvec4& f) { return {f.w, glm::dvec3(f)}; }

// scene.glsl's shapeEval: the base quadric and every perturbation of the shape.
glm::dvec4 shapeField(const PackedScene& scene, std::size_t shape, const glm::dvec3& p) {
    const auto& s = scene.shapes.at(shape);
    glm::dvec4 f = field::quadricEval(glm::dmat4(s.q), p);
    for (std::uint32_t i = 0; i < s.perturbationCount; ++i) {
        const auto& pert = scene.perturbations.at(s.firstPerturbation + i);
        f = field::addPerturbation(f, glm::dmat4(pert.q), pert.factor, p);
    }
    return f;
}

}  // namespace

FieldSample evaluateQuadric(const gpu::mat4& q, const glm::dvec3& p) {
    return unpack(field::quadricEval(glm::dmat4(q), p));
}

FieldSample evaluateShape(const PackedScene& scene, std::size_t shape, const glm::dvec3& p) {
    return unpack(shapeField(scene, shape, p));
}

FieldSample evaluateObject(const PackedScene& scene, std::size_t object, const glm::dvec3& p) {
    const auto& o = scene.objects.at(object);
    std::vector<glm::dvec4> stack;
    for (std::uint32_t n = o.firstNode; n < o.firstNode + o.nodeCount; ++n) {
        const gpu::GpuNode& node = scene.nodes.at(n);
        if (node.opcode == gpu::NODE_SHAPE) {
            stack.push_back(shapeField(scene, node.shape, p));
            continue;
        }
        if (stack.size() < 2) throw std::logic_error("malformed object program");
        const glm::dvec4 b = stack.back();
        stack.pop_back();
        stack.back() = field::csgCombine(node.opcode, stack.back(), b);
    }
    if (stack.size() != 1) throw std::logic_error("malformed object program");
    return unpack(stack.front());
}

int classifyPoint(const PackedScene& scene, const glm::dvec3& boundsMin, const glm::dvec3& boundsMax,
                  const glm::dvec3& p) {
    if (!inBox(p, boundsMin, boundsMax)) return -1;
    for (int o = int(scene.objects.size()) - 1; o >= 0; --o) {
        const auto& obj = scene.objects[std::size_t(o)];
        if (!inBox(p, glm::dvec3(obj.boxMin), glm::dvec3(obj.boxMax))) continue;
        if (evaluateObject(scene, std::size_t(o), p).value > 0.0) return o;
    }
    return -1;
}

}  // namespace caustica
