#include <caustica/evaluate.hpp>

#include <stdexcept>
#include <vector>

namespace caustica {
namespace {

bool inBox(const glm::dvec3& p, const glm::dvec3& lo, const glm::dvec3& hi) {
    return glm::all(glm::greaterThanEqual(p, lo)) && glm::all(glm::lessThanEqual(p, hi));
}

}  // namespace

FieldSample evaluateQuadric(const gpu::mat4& q, const glm::dvec3& p) {
    const glm::dvec4 h(p, 1.0);
    const glm::dvec4 qh = glm::dmat4(q) * h;
    return {glm::dot(h, qh), 2.0 * glm::dvec3(qh)};
}

FieldSample evaluateShape(const PackedScene& scene, std::size_t shape, const glm::dvec3& p) {
    const auto& s = scene.shapes.at(shape);
    FieldSample f = evaluateQuadric(s.q, p);
    for (std::uint32_t i = 0; i < s.info.y; ++i) {
        const auto& pert = scene.perturbations.at(s.info.x + i);
        const FieldSample q = evaluateQuadric(pert.q, p);
        if (q.value > 0.0) {
            const double factor = pert.factor.x;
            f.value += factor * q.value * q.value * q.value;
            f.gradient += factor * 3.0 * q.value * q.value * q.gradient;
        }
    }
    return f;
}

FieldSample evaluateObject(const PackedScene& scene, std::size_t object, const glm::dvec3& p) {
    const auto& o = scene.objects.at(object);
    std::vector<FieldSample> stack;
    for (std::uint32_t n = o.info.x; n < o.info.x + o.info.y; ++n) {
        const auto& code = scene.nodes.at(n).code;
        if (code.x == gpu::NODE_SHAPE) {
            stack.push_back(evaluateShape(scene, code.y, p));
            continue;
        }
        if (stack.size() < 2) throw std::logic_error("malformed object program");
        FieldSample b = stack.back();
        stack.pop_back();
        FieldSample& a = stack.back();
        if (code.x == gpu::NODE_UNION) {
            if (b.value > a.value) a = b;
        } else if (code.x == gpu::NODE_INTERSECT) {
            if (b.value < a.value) a = b;
        } else {
            b = {-b.value, -b.gradient};
            if (b.value < a.value) a = b;
        }
    }
    if (stack.size() != 1) throw std::logic_error("malformed object program");
    return stack.front();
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
