// Triangle meshes made in code for the render tests (the glTF reader has its own tests): a
// horizontal square, a vertical square, a UV sphere with or without vertex normals, and a checker
// texture.
#pragma once

#include <cmath>
#include <memory>
#include <string>

#include <glm/glm.hpp>

#include <caustica/dsl/scene.hpp>

namespace caustica::test {

inline void addTriangle(TriangleMesh& m, glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec2 ua = {}, glm::vec2 ub = {},
                        glm::vec2 uc = {}) {
    MeshTriangle t;
    t.position = {a, b, c};
    t.uv = {ua, ub, uc};
    m.triangles.push_back(t);
}

inline void finishModel(TriangleMesh& m) {
    if (m.materials.empty()) m.materials.push_back({});
    m.boxMin = glm::dvec3(1e30);
    m.boxMax = glm::dvec3(-1e30);
    for (const MeshTriangle& t : m.triangles)
        for (const glm::vec3& p : t.position) {
            m.boxMin = glm::min(m.boxMin, glm::dvec3(p));
            m.boxMax = glm::max(m.boxMax, glm::dvec3(p));
        }
}

// The square |x|, |z| <= half at height y, in two triangles; uv = (x, z) / uvPeriod.
inline TriangleMesh floorModel(double half, double y = 0.0, double uvPeriod = 1.0) {
    TriangleMesh m;
    const float h = float(half), yy = float(y), s = float(1.0 / uvPeriod);
    const glm::vec3 a(-h, yy, -h), b(h, yy, -h), c(h, yy, h), d(-h, yy, h);
    auto uv = [s](glm::vec3 p) { return glm::vec2(p.x, p.z) * s; };
    addTriangle(m, a, d, c, uv(a), uv(d), uv(c));
    addTriangle(m, a, c, b, uv(a), uv(c), uv(b));
    finishModel(m);
    return m;
}

// The square x in [x0, x1], y in [y0, y1] at depth z (facing +z and -z alike).
inline TriangleMesh wallModel(double x0, double x1, double y0, double y1, double z) {
    TriangleMesh m;
    const float zz = float(z);
    const glm::vec3 a{float(x0), float(y0), zz}, b{float(x1), float(y0), zz}, c{float(x1), float(y1), zz},
        d{float(x0), float(y1), zz};
    addTriangle(m, a, b, c);
    addTriangle(m, a, c, d);
    finishModel(m);
    return m;
}

// A UV sphere (`segments` around, `rings` from pole to pole) with vertex normals where `smooth`.
inline TriangleMesh sphereModel(glm::dvec3 centre, double radius, int segments, int rings, bool smooth) {
    TriangleMesh m;
    auto dir = [&](int i, int j) {
        const double theta = 3.14159265358979323846 * j / rings, phi = 2.0 * 3.14159265358979323846 * i / segments;
        return glm::dvec3(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
    };
    for (int j = 0; j < rings; ++j)
        for (int i = 0; i < segments; ++i) {
            const glm::dvec3 v[4] = {dir(i, j), dir(i + 1, j), dir(i + 1, j + 1), dir(i, j + 1)};
            const int tris[2][3] = {{0, 2, 1}, {0, 3, 2}};
            for (const auto& t : tris) {
                MeshTriangle tri;
                for (int k = 0; k < 3; ++k) {
                    tri.position[std::size_t(k)] = glm::vec3(centre + radius * v[t[k]]);
                    tri.normal[std::size_t(k)] = glm::vec3(v[t[k]]);
                }
                tri.smooth = smooth;
                const glm::vec3 e1 = tri.position[1] - tri.position[0], e2 = tri.position[2] - tri.position[0];
                if (glm::length(glm::cross(e1, e2)) > 1e-9f) m.triangles.push_back(tri);
            }
        }
    finishModel(m);
    return m;
}

// A checker of `cells` x `cells` squares of `texels` texels each, red (1, 0, 0) and white.
inline MeshTexture checkerTexture(int cells, int texels) {
    MeshTexture t;
    t.width = t.height = cells * texels;
    t.rgba.resize(std::size_t(t.width) * std::size_t(t.height) * 4);
    for (int y = 0; y < t.height; ++y)
        for (int x = 0; x < t.width; ++x) {
            const bool red = ((x / texels) + (y / texels)) % 2 == 0;
            std::uint8_t* p = &t.rgba[(std::size_t(y) * std::size_t(t.width) + std::size_t(x)) * 4];
            p[0] = 255;
            p[1] = red ? 0 : 255;
            p[2] = red ? 0 : 255;
            p[3] = 255;
        }
    return t;
}

// Whether the checker of checkerTexture(cells, ...) is red at texture coordinates uv (repeat;
// v runs down the image).
inline bool checkerRedAt(glm::dvec2 uv, int cells) {
    const double u = uv.x - std::floor(uv.x), v = uv.y - std::floor(uv.y);
    return (int(u * cells) + int(v * cells)) % 2 == 0;
}
// How far uv lies from the nearest border between the checker's squares (in uv units).
inline double checkerBorderDistance(glm::dvec2 uv, int cells) {
    auto d = [cells](double x) {
        const double f = x * cells - std::floor(x * cells);
        return std::min(f, 1.0 - f) / cells;
    };
    return std::min(d(uv.x), d(uv.y));
}

inline Mesh meshOf(std::string name, TriangleMesh model, int material = -1) {
    Mesh m;
    m.name = std::move(name);
    m.file = "(made in code)";
    m.material = material;
    m.model = std::make_shared<const TriangleMesh>(std::move(model));
    return m;
}

}  // namespace caustica::test
