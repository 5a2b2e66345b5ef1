#include "caustica/dsl/quadrics.hpp"

#include <cmath>

#include <glm/gtc/constants.hpp>

namespace caustica::quadrics {

Quadric fromPolynomial(const glm::dmat3& a, const glm::dvec3& b, double c) {
    Quadric q;
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) q.m[j][i] = 0.5 * (a[j][i] + a[i][j]);
        q.m[3][i] = 0.5 * b[i];
        q.m[i][3] = 0.5 * b[i];
    }
    q.m[3][3] = c;
    return q;
}

Quadric centered(const glm::dmat3& a, const glm::dvec3& beta, double gamma, const glm::dvec3& center) {
    // d^T A d + beta.d + gamma with d = x - c
    //   = x^T A x + (beta - 2 A c).x + (c^T A c - beta.c + gamma)   (A symmetric)
    glm::dvec3 ac = a * center;
    return fromPolynomial(a, beta - 2.0 * ac, glm::dot(center, ac) - glm::dot(beta, center) + gamma);
}

namespace {
glm::dmat3 outer(const glm::dvec3& u) {
    glm::dmat3 m(0.0);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) m[j][i] = u[i] * u[j];
    return m;
}
const glm::dmat3 kIdentity(1.0);
}  // namespace

Quadric sphere(const glm::dvec3& center, double radius) {
    return centered(kIdentity * (-1.0 / (radius * radius)), glm::dvec3(0.0), 1.0, center);
}

Quadric ellipsoid(const glm::dvec3& center, const glm::dvec3& radii) {
    glm::dmat3 a(0.0);
    for (int i = 0; i < 3; ++i) a[i][i] = -1.0 / (radii[i] * radii[i]);
    return centered(a, glm::dvec3(0.0), 1.0, center);
}

Quadric cylinder(const glm::dvec3& center, const glm::dvec3& axis, double radius) {
    glm::dvec3 u = glm::normalize(axis);
    return centered((kIdentity - outer(u)) * (-1.0 / (radius * radius)), glm::dvec3(0.0), 1.0, center);
}

Quadric cone(const glm::dvec3& apex, const glm::dvec3& axis, double angleDeg) {
    glm::dvec3 u = glm::normalize(axis);
    // Inside where the angle to the axis is below the half-angle: cos² of it above cos²θ.
    double c = std::cos(angleDeg * glm::pi<double>() / 180.0);
    return centered(outer(u) - kIdentity * (c * c), glm::dvec3(0.0), 0.0, apex);
}

Quadric paraboloid(const glm::dvec3& vertex, const glm::dvec3& axis, double focal) {
    glm::dvec3 u = glm::normalize(axis);
    double k = 1.0 / (16.0 * focal * focal);
    return centered((kIdentity - outer(u)) * (-k), u * (4.0 * focal * k), 0.0, vertex);
}

Quadric plane(const glm::dvec3& point, const glm::dvec3& normal) {
    glm::dvec3 n = glm::normalize(normal);
    return centered(glm::dmat3(0.0), -n, 0.0, point);
}

Quadric general(double xx, double yy, double zz, double xy, double yz, double xz, double x, double y,
                double z, double c) {
    glm::dmat3 a(0.0);
    a[0][0] = xx;
    a[1][1] = yy;
    a[2][2] = zz;
    a[1][0] = a[0][1] = 0.5 * xy;
    a[2][1] = a[1][2] = 0.5 * yz;
    a[2][0] = a[0][2] = 0.5 * xz;
    return fromPolynomial(a, {x, y, z}, c);
}

double evaluate(const Quadric& q, const glm::dvec3& p) {
    glm::dvec4 h(p, 1.0);
    return glm::dot(h, q.m * h);
}

glm::dvec3 gradient(const Quadric& q, const glm::dvec3& p) {
    glm::dvec4 h(p, 1.0);
    return 2.0 * glm::dvec3(q.m * h);
}

Quadric transformed(const Quadric& q, const glm::dmat4& inverse) {
    Quadric out;
    out.m = glm::transpose(inverse) * q.m * inverse;
    // Keep it exactly symmetric despite rounding.
    for (int i = 0; i < 4; ++i)
        for (int j = i + 1; j < 4; ++j) {
            double v = 0.5 * (out.m[j][i] + out.m[i][j]);
            out.m[j][i] = out.m[i][j] = v;
        }
    return out;
}

void Transform::translate(const glm::dvec3& t) {
    glm::dmat4 f(1.0), b(1.0);
    f[3] = glm::dvec4(t, 1.0);
    b[3] = glm::dvec4(-t, 1.0);
    forward = f * forward;
    inverse = inverse * b;
}

void Transform::rotate(const glm::dvec3& axis, double degrees) {
    glm::dvec3 u = glm::normalize(axis);
    double a = degrees * glm::pi<double>() / 180.0;
    double c = std::cos(a), s = std::sin(a), t = 1.0 - c;
    // Rodrigues: R = c I + s [u]x + t u u^T (columns below).
    glm::dmat4 r(1.0);
    r[0] = glm::dvec4(c + t * u.x * u.x, t * u.x * u.y + s * u.z, t * u.x * u.z - s * u.y, 0.0);
    r[1] = glm::dvec4(t * u.x * u.y - s * u.z, c + t * u.y * u.y, t * u.y * u.z + s * u.x, 0.0);
    r[2] = glm::dvec4(t * u.x * u.z + s * u.y, t * u.y * u.z - s * u.x, c + t * u.z * u.z, 0.0);
    forward = r * forward;
    inverse = inverse * glm::transpose(r);
}

void Transform::scale(const glm::dvec3& s) {
    glm::dmat4 f(1.0), b(1.0);
    for (int i = 0; i < 3; ++i) {
        f[i][i] = s[i];
        b[i][i] = 1.0 / s[i];
    }
    forward = f * forward;
    inverse = inverse * b;
}

Transform Transform::then(const Transform& outer) const {
    Transform t;
    t.forward = outer.forward * forward;
    t.inverse = inverse * outer.inverse;
    return t;
}

void ellipsoidBox(const glm::dvec3& center, const glm::dvec3& radii, const glm::dmat4& objectToWorld,
                  glm::dvec3& boxMin, glm::dvec3& boxMax) {
    // World points: M c + (L diag(r)) u with |u| <= 1; the half-extent along axis i is the length
    // of row i of L diag(r).
    glm::dvec3 c = glm::dvec3(objectToWorld * glm::dvec4(center, 1.0));
    for (int i = 0; i < 3; ++i) {
        double sum = 0.0;
        for (int j = 0; j < 3; ++j) {
            double e = objectToWorld[j][i] * radii[j];
            sum += e * e;
        }
        double h = std::sqrt(sum);
        boxMin[i] = c[i] - h;
        boxMax[i] = c[i] + h;
    }
}

}  // namespace caustica::quadrics
