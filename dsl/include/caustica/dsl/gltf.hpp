// Reading glTF 2.0 models (`.gltf` with its buffers and images, or `.glb`) into triangle meshes,
// for the scene language's `mesh` statement (docs/scene-language.md, "Meshes"). Plain data, no
// Vulkan; the glTF parser stays inside the library.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "caustica/dsl/mesh.hpp"

namespace caustica {

// A model with more triangles than this (every instance of a glTF mesh counted) is refused.
inline constexpr std::uint64_t kMaxMeshTriangles = 16'000'000;

// Model files (and each of their buffers and images) larger than this are refused.
inline constexpr std::uint64_t kMaxGltfFileBytes = std::uint64_t(2) << 30;

struct GltfLoad {
    std::shared_ptr<TriangleMesh> mesh;  // null when the model could not be read
    std::string error;                   // why not: one line, the glTF parser's own words included
    std::uint64_t triangles = 0;         // how many the model has, also when it has too many
    // What the model holds that is not read, named once each in file order of kind:
    // "animations", "skins", "morph targets", "cameras", "lights (KHR_lights_punctual)",
    // "extension 'NAME'" (one used, not required).
    std::vector<std::string> ignored;
};

// Progress of reading a large model, for a program to show: the model's path and the fraction of
// its triangles built, from 0 (its file parsed) to 1 (done). Called on the reading thread, only
// for models of at least kGltfProgressTriangles triangles. One hook for the process, set before
// models are read (e.g. by the command-line program when stderr is a terminal); empty: none.
using GltfProgress = std::function<void(const std::string& path, double fraction)>;
inline constexpr std::uint64_t kGltfProgressTriangles = 1'000'000;
void setGltfProgress(GltfProgress progress);

// Reads the model at `path`: the default scene (else scene 0, else every root node) with its node
// hierarchy's transforms, then `transform` (world space) on the whole model. Every primitive of
// every mesh must be triangles; a required extension is refused. Never throws for bad input: the
// result's `error` says what is wrong.
//
// In the mesh: the triangles in the order of the nodes (depth first), their primitives and their
// indices; `materials` are the file's in its order (a triangle's index is its glTF material's),
// then glTF's default material where a primitive has none or the file has no materials;
// `textures` one per image that a material's base colour uses, in the order first used. A flat
// triangle's `normal`s are zero (the face's own is that of its corners' winding).
GltfLoad loadGltf(const std::string& path, const glm::dmat4& transform = glm::dmat4(1.0));

}  // namespace caustica
