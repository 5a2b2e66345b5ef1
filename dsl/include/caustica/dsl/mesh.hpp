// Triangle meshes read from glTF files (`mesh NAME { file "model.glb" ... }`): every triangle
// primitive of every mesh of the file's default scene, the node hierarchy's transforms and the
// scene's own transform applied (world space), with the glTF materials' base colour and
// metallic-roughness factors and their base colour textures. Plain data, no Vulkan.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace caustica {

// A base colour texture, decoded: 4 bytes per texel (r, g, b, a as stored, sRGB-encoded), rows
// from the image's top (glTF's uv (0, 0) is the image's top-left corner). Sampled with repeat.
struct MeshTexture {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> rgba;
};

// A glTF material's part that the receivers' shading uses (glTF's defaults where absent).
struct MeshMaterial {
    glm::dvec3 baseColor{1.0};  // linear rgb, baseColorFactor
    int texture = -1;           // baseColorTexture: index into TriangleMesh::textures, -1 none
    double metallic = 1.0;      // metallicFactor
    double roughness = 1.0;     // roughnessFactor
};

struct MeshTriangle {
    std::array<glm::vec3, 3> position{};  // world space
    std::array<glm::vec3, 3> normal{};    // world space, unit; used where `smooth`
    std::array<glm::vec2, 3> uv{};        // TEXCOORD_0, (0, 0) where the primitive has none
    std::uint32_t material = 0;           // index into TriangleMesh::materials
    bool smooth = false;                  // the primitive has NORMAL (interpolated); else flat
};

struct TriangleMesh {
    std::vector<MeshTriangle> triangles;
    std::vector<MeshMaterial> materials;  // at least one (glTF's default material)
    std::vector<MeshTexture> textures;
    glm::dvec3 boxMin{0.0}, boxMax{0.0};  // world-space box of the triangles
};

}  // namespace caustica
