// The optics the renderers' shaders evaluate (glsl/common/scene.glsl), written out again in double
// precision so that tests can compute expected answers: Fresnel reflectance of a dielectric,
// GGX with Smith-Schlick masking, and the Cook-Torrance highlight of an interface.
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/glm.hpp>

namespace caustica::test {

// Exact Fresnel reflectance of a dielectric interface (unpolarised).
inline double fresnel(double cosI, double n1, double n2) {
    cosI = std::clamp(cosI, 0.0, 1.0);
    const double sinT2 = (n1 / n2) * (n1 / n2) * (1.0 - cosI * cosI);
    if (sinT2 >= 1.0) return 1.0;
    const double cosT = std::sqrt(1.0 - sinT2);
    const double rs = (n1 * cosI - n2 * cosT) / (n1 * cosI + n2 * cosT);
    const double rp = (n2 * cosI - n1 * cosT) / (n2 * cosI + n1 * cosT);
    return 0.5 * (rs * rs + rp * rp);
}

// The Cook-Torrance (GGX, Smith-Schlick) highlight of an interface from n1 into n2, times n.l:
// the radiance it reflects towards v is this times the irradiance a collimated light of direction
// -l brings per area perpendicular to it.
inline double cookTorrance(const glm::dvec3& n, const glm::dvec3& v, const glm::dvec3& l, double alpha, double n1,
                           double n2) {
    const double nl = glm::dot(n, l), nv = glm::dot(n, v);
    if (nl <= 0.0 || nv <= 0.0) return 0.0;
    const glm::dvec3 h = glm::normalize(l + v);
    alpha = std::max(alpha, 1e-3);
    const double a2 = alpha * alpha, nh = std::max(glm::dot(n, h), 0.0);
    const double d = nh * nh * (a2 - 1.0) + 1.0;
    const double ggx = a2 / (3.14159265358979323846 * d * d);
    const double k = alpha * 0.5;
    auto g1 = [k](double x) { return x / (x * (1.0 - k) + k); };
    return fresnel(glm::dot(v, h), n1, n2) * ggx * g1(nl) * g1(nv) / (4.0 * nv);
}

}  // namespace caustica::test
