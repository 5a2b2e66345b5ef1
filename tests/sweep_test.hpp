// Helpers for tests that check rendered pictures against geometry: the camera ray of a pixel,
// exactly as view_init.comp builds it, and the luminance of a pixel.
#pragma once

#include <cmath>

#include <glm/glm.hpp>

#include <caustica/dsl/scene.hpp>

namespace caustica::test {

inline constexpr double kPi = 3.14159265358979323846;

struct Ray {
    glm::dvec3 origin, dir;
};

// The camera ray through the centre of pixel (x, y), row 0 at the top.
inline Ray pixelRay(const Scene& s, int x, int y) {
    const glm::dvec3 f = glm::normalize(s.camera.target - s.camera.eye);
    const glm::dvec3 r = glm::normalize(glm::cross(f, s.camera.up));
    const glm::dvec3 u = glm::cross(r, f);
    const double t = std::tan(glm::radians(s.camera.fov) * 0.5);
    const double aspect = double(s.render.width) / s.render.height;
    const double nx = (x + 0.5) / s.render.width * 2.0 - 1.0;
    const double ny = (y + 0.5) / s.render.height * 2.0 - 1.0;
    return {s.camera.eye, glm::normalize(f + nx * t * aspect * r - ny * t * u)};
}

// Mean of a pixel's three colour channels.
inline double luminance(const float* p) { return (p[0] + p[1] + p[2]) / 3.0; }

}  // namespace caustica::test
