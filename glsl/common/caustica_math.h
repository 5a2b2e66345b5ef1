// The prelude of the math that the C++ engine and the GLSL shaders compile from one source
// (caustica_field.h, caustica_shading.h). Those functions are written in the subset both
// languages share, with the scalar and vector types spelled real, real3, real4 and realmat4:
//
//   GLSL: float, vec3, vec4, mat4 (the shaders' precision; the built-ins are GLSL's own).
//   C++:  double, glm::dvec3, glm::dvec4, glm::dmat4, so that the CPU forms are the references
//         the shaders are checked against; the built-ins they call (dot, normalize, length,
//         min, max, clamp, sqrt) are glm's and the standard library's.
//
// The common subset has no swizzles (glm has none by default: write real3(v) for v.xyz), no
// out/inout parameters (each function returns its result) and no GLSL-only built-ins. A literal
// such as 0.5 is a float in GLSL and a double in C++, as each needs.
//
// In C++ each shared header puts its functions into a namespace of its own (caustica::field,
// caustica::shading), opened by CAUSTICA_SHARED_BEGIN, that sees caustica::math's types and
// built-ins, and marks each function CAUSTICA_SHARED_FN (inline: a header's definitions); in
// GLSL the macros are empty and the functions are global, as the shaders call them.
#ifndef CAUSTICA_MATH_H
#define CAUSTICA_MATH_H

#ifdef __cplusplus
#include <cmath>
#include <cstdint>
#include <glm/glm.hpp>

namespace caustica::math {
using real = double;
using real3 = glm::dvec3;
using real4 = glm::dvec4;
using realmat4 = glm::dmat4;
using uint = std::uint32_t;
using glm::clamp;
using glm::cross;
using glm::dot;
using glm::length;
using glm::max;
using glm::min;
using glm::normalize;
using std::abs;
using std::cos;
using std::exp;
using std::log;
using std::sin;
using std::sqrt;
}  // namespace caustica::math

#define CAUSTICA_SHARED_BEGIN(NS) \
    namespace caustica::NS {      \
    using namespace ::caustica::math;
#define CAUSTICA_SHARED_END }
#define CAUSTICA_SHARED_FN inline
// A constant of the shared math (a compile-time constant in C++).
#define CAUSTICA_SHARED_CONST inline constexpr
#else
#define real float
#define real3 vec3
#define real4 vec4
#define realmat4 mat4
#define CAUSTICA_SHARED_BEGIN(NS)
#define CAUSTICA_SHARED_END
#define CAUSTICA_SHARED_FN
#define CAUSTICA_SHARED_CONST const
#endif

#endif  // CAUSTICA_MATH_H
