// CPU evaluation of the packed object trees: the functions of glsl/common/caustica_field.h that the
// shaders run (glsl/common/scene.glsl), compiled here in double precision. Used by tests and by tools
// that need F' off the GPU.
#pragma once

#include <glm/glm.hpp>

#include <caustica/pack.hpp>

namespace caustica {

// F' and its analytic gradient at a point.
struct FieldSample {
    double value = 0.0;
    glm::dvec3 gradient{0.0};
};

FieldSample evaluateQuadric(const gpu::mat4& q, const glm::dvec3& p);
FieldSample evaluateShape(const PackedScene& scene, std::size_t shape, const glm::dvec3& p);
FieldSample evaluateObject(const PackedScene& scene, std::size_t object, const glm::dvec3& p);

// The object that owns p (the last declared whose inside holds it), or -1; points outside the
// bounds belong to none.
int classifyPoint(const PackedScene& scene, const glm::dvec3& boundsMin, const glm::dvec3& boundsMax,
                  const glm::dvec3& p);

}  // namespace caustica
