// Quadric construction for the scene language's shapes (object space, inside positive) and their
// affine transforms. F(x) = [x 1]^T m [x 1] with m symmetric.
#pragma once

#include <glm/glm.hpp>

#include "caustica/dsl/scene.hpp"

namespace caustica::quadrics {

// F = x^T A x + b.x + c.
Quadric fromPolynomial(const glm::dmat3& a, const glm::dvec3& b, double c);
// F = d^T A d + beta.d + gamma with d = x - center.
Quadric centered(const glm::dmat3& a, const glm::dvec3& beta, double gamma, const glm::dvec3& center);

Quadric sphere(const glm::dvec3& center, double radius);                  // 1 - |d|^2/r^2
Quadric ellipsoid(const glm::dvec3& center, const glm::dvec3& radii);     // 1 - sum (d_i/r_i)^2
Quadric cylinder(const glm::dvec3& center, const glm::dvec3& axis, double radius);  // 1 - |d_perp|^2/r^2
// Double cone: (d.a)^2 - |d|^2 sin^2(angle), both nappes inside; angle is the half-angle in degrees.
Quadric cone(const glm::dvec3& apex, const glm::dvec3& axis, double angleDeg);
// (4 f h - |d_perp|^2) / (4f)^2 with h = d.a: opens along +axis, focus at vertex + f axis.
Quadric paraboloid(const glm::dvec3& vertex, const glm::dvec3& axis, double focal);
// -(x - p).n: inside is the side the normal points away from.
Quadric plane(const glm::dvec3& point, const glm::dvec3& normal);
// xx x^2 + yy y^2 + zz z^2 + xy xy + yz yz + xz xz + x x + y y + z z + c.
Quadric general(double xx, double yy, double zz, double xy, double yz, double xz, double x, double y,
                double z, double c);

double evaluate(const Quadric& q, const glm::dvec3& p);
glm::dvec3 gradient(const Quadric& q, const glm::dvec3& p);

// The quadric of the transformed shape: inverse^T q inverse, where `inverse` maps world to object.
Quadric transformed(const Quadric& q, const glm::dmat4& inverse);

// An affine object-to-world map with its exact inverse, composed one step at a time.
struct Transform {
    glm::dmat4 forward{1.0};  // object -> world
    glm::dmat4 inverse{1.0};  // world -> object
    // Each applies after what is already there (in world space).
    void translate(const glm::dvec3& t);
    void rotate(const glm::dvec3& axis, double degrees);  // right-handed about `axis` through the origin
    void scale(const glm::dvec3& s);
    // This map first, then `outer`.
    Transform then(const Transform& outer) const;
};

// World box of the ellipsoid center + diag(radii) u, |u| <= 1, mapped by `objectToWorld`.
void ellipsoidBox(const glm::dvec3& center, const glm::dvec3& radii, const glm::dmat4& objectToWorld,
                  glm::dvec3& boxMin, glm::dvec3& boxMax);

}  // namespace caustica::quadrics
