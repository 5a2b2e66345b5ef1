// Transfer functions: a material's properties as piecewise-linear functions of F'.
#include "caustica/dsl/scene.hpp"

namespace caustica {

const char* transferKeyName(TransferKey key) {
    switch (key) {
        case TransferKey::Ior: return "ior";
        case TransferKey::Absorption: return "absorption";
        case TransferKey::Scattering: return "scattering";
        case TransferKey::Emission: return "emission";
    }
    return "?";
}

glm::dvec3 evaluateTransfer(const std::vector<TransferPoint>& points, double f, const glm::dvec3& constant) {
    if (points.empty()) return constant;
    if (f <= points.front().at) return points.front().value;
    for (std::size_t i = 1; i < points.size(); ++i) {
        const TransferPoint &a = points[i - 1], &b = points[i];
        if (f <= b.at) {
            const double span = b.at - a.at;
            return span > 0.0 ? a.value + (b.value - a.value) * ((f - a.at) / span) : b.value;
        }
    }
    return points.back().value;
}

}  // namespace caustica
