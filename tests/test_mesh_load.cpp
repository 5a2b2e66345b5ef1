// Triangle meshes: glTF models read into the scene model (caustica/dsl/gltf.hpp) and the scene
// language's `mesh` statement: the models of tests/models and samples/models (scripts/make-models),
// the node hierarchy's transforms and the scene's after them, the errors and the warning.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>

#include <caustica/dsl/format.hpp>
#include <caustica/dsl/gltf.hpp>
#include <caustica/dsl/lexer.hpp>
#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>

#include "cli_test.hpp"

using namespace caustica;
namespace fs = std::filesystem;

namespace {

const fs::path kModels = fs::path(CAUSTICA_SOURCE_DIR) / "tests" / "models";
const fs::path kSampleModels = fs::path(CAUSTICA_SOURCE_DIR) / "samples" / "models";

std::string model(const std::string& name) { return (kModels / name).string(); }

TriangleMesh load(const std::string& path, const glm::dmat4& transform = glm::dmat4(1.0)) {
    GltfLoad r = loadGltf(path, transform);
    EXPECT_TRUE(r.mesh) << r.error;
    return r.mesh ? *r.mesh : TriangleMesh{};
}

glm::dvec3 faceNormal(const MeshTriangle& t) {
    const glm::dvec3 p0(t.position[0]), p1(t.position[1]), p2(t.position[2]);
    return glm::normalize(glm::cross(p1 - p0, p2 - p0));
}
glm::dvec3 centroid(const MeshTriangle& t) {
    return (glm::dvec3(t.position[0]) + glm::dvec3(t.position[1]) + glm::dvec3(t.position[2])) / 3.0;
}

void expectNear(const glm::dvec3& a, const glm::dvec3& b, double tolerance, const std::string& what) {
    EXPECT_NEAR(a.x, b.x, tolerance) << what;
    EXPECT_NEAR(a.y, b.y, tolerance) << what;
    EXPECT_NEAR(a.z, b.z, tolerance) << what;
}

// The box of the triangles, computed here.
void expectBox(const TriangleMesh& m, const glm::dvec3& lo, const glm::dvec3& hi, double tolerance = 1e-6) {
    glm::dvec3 mn(1e300), mx(-1e300);
    for (auto& t : m.triangles)
        for (auto& p : t.position) mn = glm::min(mn, glm::dvec3(p)), mx = glm::max(mx, glm::dvec3(p));
    expectNear(mn, lo, tolerance, "lowest corner of the triangles");
    expectNear(mx, hi, tolerance, "highest corner of the triangles");
    expectNear(m.boxMin, lo, tolerance, "boxMin");
    expectNear(m.boxMax, hi, tolerance, "boxMax");
}

// A scene around mesh statements, line 3 on.
const std::string kHead =
    "light { direction 0 -1 -1 irradiance 1 1 1 }\n"
    "material paint { albedo 0.5 0.5 0.5 }  material glass { ior 1.5 }\n";

std::string quoted(const std::string& path) { return "\"" + path + "\""; }

LoadResult sceneWith(const std::string& meshes, const std::string& filename = "t.scene") {
    return parseSceneText(kHead + "object lens { material glass sphere { center 0 0 0 radius 0.1 } }\n" + meshes,
                          filename);
}

std::vector<std::string> errors(const LoadResult& r) {
    std::vector<std::string> out;
    for (auto& d : r.diagnostics)
        if (d.isError()) out.push_back(d.str());
    return out;
}
std::vector<std::string> warnings(const LoadResult& r) {
    std::vector<std::string> out;
    for (auto& d : r.diagnostics)
        if (!d.isError()) out.push_back(d.str());
    return out;
}

bool startsWith(const std::string& s, const std::string& prefix) { return s.compare(0, prefix.size(), prefix) == 0; }

// A scratch directory, removed afterwards.
struct ScratchDir {
    fs::path path;
    explicit ScratchDir(const std::string& name)
        : path(fs::temp_directory_path() / fmt::format("caustica-mesh-{}-{}", name, ::getpid())) {
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~ScratchDir() { fs::remove_all(path); }
    std::string write(const std::string& name, const std::string& text) const {
        const fs::path file = path / name;
        fs::create_directories(file.parent_path());
        std::ofstream(file, std::ios::binary) << text;
        return file.string();
    }
};

// The current directory changed for the test's length.
struct InDirectory {
    fs::path previous = fs::current_path();
    explicit InDirectory(const fs::path& dir) { fs::current_path(dir); }
    ~InDirectory() { fs::current_path(previous); }
};

}  // namespace

// ---- the models, one by one -------------------------------------------------------------------------

TEST(MeshLoad, QuadIsTwoFlatTrianglesWithTheDefaultMaterial) {
    const TriangleMesh m = load(model("quad.glb"));
    ASSERT_EQ(m.triangles.size(), 2u);
    expectBox(m, {-4, 0, -4}, {4, 0, 4});
    ASSERT_EQ(m.materials.size(), 1u);  // glTF's default material
    EXPECT_EQ(m.materials[0].baseColor, glm::dvec3(1.0));
    EXPECT_EQ(m.materials[0].metallic, 1.0);
    EXPECT_EQ(m.materials[0].roughness, 1.0);
    EXPECT_EQ(m.materials[0].texture, -1);
    EXPECT_TRUE(m.textures.empty());
    for (auto& t : m.triangles) {
        EXPECT_FALSE(t.smooth);
        EXPECT_EQ(t.material, 0u);
        for (auto& uv : t.uv) EXPECT_EQ(uv, glm::vec2(0.0f));
        EXPECT_GT(faceNormal(t).y, 0.999) << "wound counter-clockwise seen from +y";
    }
}

TEST(MeshLoad, TexturedQuadDecodesItsCheckerTexture) {
    const TriangleMesh m = load(model("quad-textured.gltf"));
    ASSERT_EQ(m.triangles.size(), 2u);
    expectBox(m, {-4, 0, -4}, {4, 0, 4});
    ASSERT_EQ(m.materials.size(), 1u);
    EXPECT_EQ(m.materials[0].baseColor, glm::dvec3(1.0));
    EXPECT_EQ(m.materials[0].metallic, 0.0);
    ASSERT_EQ(m.materials[0].texture, 0);
    ASSERT_EQ(m.textures.size(), 1u);
    const MeshTexture& tex = m.textures[0];
    ASSERT_EQ(tex.width, 2);
    ASSERT_EQ(tex.height, 2);
    ASSERT_EQ(tex.rgba.size(), 16u);
    const std::vector<std::uint8_t> red = {255, 0, 0, 255}, white = {255, 255, 255, 255};
    auto texel = [&](int x, int y) {
        auto at = tex.rgba.begin() + (y * tex.width + x) * 4;
        return std::vector<std::uint8_t>(at, at + 4);
    };
    EXPECT_EQ(texel(0, 0), red) << "the top row comes first";
    EXPECT_EQ(texel(1, 0), white);
    EXPECT_EQ(texel(0, 1), white);
    EXPECT_EQ(texel(1, 1), red);
    // uv 0..1 over the square: u along +x, v along +z.
    for (auto& t : m.triangles) {
        for (int k = 0; k < 3; ++k) {
            const glm::vec3 p = t.position[std::size_t(k)];
            EXPECT_FLOAT_EQ(t.uv[std::size_t(k)].x, (p.x + 4.0f) / 8.0f);
            EXPECT_FLOAT_EQ(t.uv[std::size_t(k)].y, (p.z + 4.0f) / 8.0f);
        }
    }
}

TEST(MeshLoad, BoxIsAFlatUnitCubeWoundOutwards) {
    const TriangleMesh m = load(model("box.glb"));
    ASSERT_EQ(m.triangles.size(), 12u);
    expectBox(m, glm::dvec3(-0.5), glm::dvec3(0.5));
    for (auto& t : m.triangles) {
        EXPECT_FALSE(t.smooth);
        const glm::dvec3 n = faceNormal(t);
        EXPECT_GT(glm::dot(n, centroid(t)), 0.0) << "outward";
        EXPECT_NEAR(std::max({std::abs(n.x), std::abs(n.y), std::abs(n.z)}), 1.0, 1e-6) << "axis-aligned faces";
    }
}

TEST(MeshLoad, SmoothBallHasRadialUnitNormals) {
    const TriangleMesh m = load(model("ball-smooth.glb"));
    ASSERT_EQ(m.triangles.size(), 12u * 8u * 2u - 2u * 12u);  // the rings at the poles are fans
    expectBox(m, glm::dvec3(-0.5), glm::dvec3(0.5), 1e-6);
    for (auto& t : m.triangles) {
        EXPECT_TRUE(t.smooth);
        for (int k = 0; k < 3; ++k) {
            const glm::dvec3 n(t.normal[std::size_t(k)]), p(t.position[std::size_t(k)]);
            EXPECT_NEAR(glm::length(n), 1.0, 1e-6);
            EXPECT_NEAR(glm::length(p), 0.5, 1e-6);
            expectNear(n, p / 0.5, 1e-5, "normal along the radius");
            EXPECT_GT(glm::dot(n, faceNormal(t)), 0.5) << "winding agrees with the normals";
        }
    }
    // TEXCOORD_0 is read: u goes round, v from the top.
    const bool anyUv = std::any_of(m.triangles.begin(), m.triangles.end(),
                                   [](const MeshTriangle& t) { return t.uv[0] != glm::vec2(0.0f) || t.uv[1] != glm::vec2(0.0f); });
    EXPECT_TRUE(anyUv);
}

TEST(MeshLoad, FlatBallHasNoNormals) {
    const TriangleMesh m = load(model("ball-flat.glb"));
    const TriangleMesh smooth = load(model("ball-smooth.glb"));
    ASSERT_EQ(m.triangles.size(), smooth.triangles.size());
    for (std::size_t i = 0; i < m.triangles.size(); ++i) {
        EXPECT_FALSE(m.triangles[i].smooth);
        EXPECT_EQ(m.triangles[i].position, smooth.triangles[i].position);
        EXPECT_GT(glm::dot(faceNormal(m.triangles[i]), centroid(m.triangles[i])), 0.0) << "outward";
    }
}

// parent: translation (1, 2, 3); child: rotation 90 degrees about z, scale (2, 0.5, 1); the triangle
// (0,0,0) (1,0,0) (0,1,1) with its own normal. Buffer in a data: URI.
glm::dmat4 hierarchyMatrix() {
    const glm::dmat4 parent = glm::translate(glm::dmat4(1.0), glm::dvec3(1, 2, 3));
    const glm::dmat4 child = glm::rotate(glm::dmat4(1.0), glm::radians(90.0), glm::dvec3(0, 0, 1)) *
                             glm::scale(glm::dmat4(1.0), glm::dvec3(2, 0.5, 1));
    return parent * child;
}

void expectHierarchyTriangle(const TriangleMesh& m, const glm::dmat4& world) {
    ASSERT_EQ(m.triangles.size(), 1u);
    const MeshTriangle& t = m.triangles[0];
    const glm::dvec3 local[3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 1}};
    const bool mirrored = glm::determinant(glm::dmat3(world)) < 0.0;
    for (int k = 0; k < 3; ++k) {
        // A mirroring transform swaps the last two corners.
        const int corner = mirrored && k > 0 ? 3 - k : k;
        expectNear(glm::dvec3(t.position[std::size_t(k)]), glm::dvec3(world * glm::dvec4(local[corner], 1.0)), 1e-5,
                   fmt::format("corner {}", k));
    }
    ASSERT_TRUE(t.smooth);
    const glm::dvec3 expected =
        glm::normalize(glm::transpose(glm::inverse(glm::dmat3(world))) * glm::normalize(glm::dvec3(0, -1, 1)));
    for (auto& n : t.normal) expectNear(glm::dvec3(n), expected, 1e-5, "normal by the inverse transpose");
    EXPECT_GT(glm::dot(faceNormal(t), expected), 0.999) << "the normal is the transformed triangle's own";
}

TEST(MeshLoad, HierarchyTransformsLandTheTriangleWhereTheMatricesSay) {
    expectHierarchyTriangle(load(model("hierarchy.gltf")), hierarchyMatrix());
    // The scene's transform after the file's own.
    const glm::dmat4 scene = glm::translate(glm::dmat4(1.0), glm::dvec3(0, -1, 0)) *
                             glm::rotate(glm::dmat4(1.0), glm::radians(30.0), glm::dvec3(0, 1, 0)) *
                             glm::scale(glm::dmat4(1.0), glm::dvec3(3, 2, 1));
    expectHierarchyTriangle(load(model("hierarchy.gltf"), scene), scene * hierarchyMatrix());
}

TEST(MeshLoad, MirroringKeepsTheWindingWithTheNormals) {
    const glm::dmat4 mirror = glm::scale(glm::dmat4(1.0), glm::dvec3(-1, 1, 1));
    for (auto& t : load(model("box.glb"), mirror).triangles)
        EXPECT_GT(glm::dot(faceNormal(t), centroid(t)), 0.0) << "still outward";
    for (auto& t : load(model("ball-smooth.glb"), mirror).triangles) {
        for (int k = 0; k < 3; ++k) {
            const glm::dvec3 n(t.normal[std::size_t(k)]);
            expectNear(n, glm::dvec3(t.position[std::size_t(k)]) / 0.5, 1e-5, "normal still outward");
            EXPECT_GT(glm::dot(n, faceNormal(t)), 0.5);
        }
    }
    expectHierarchyTriangle(load(model("hierarchy.gltf"), mirror), mirror * hierarchyMatrix());
}

TEST(MeshLoad, SampleFloorIsTexturedAndRepeats) {
    const TriangleMesh m = load((kSampleModels / "floor.gltf").string());
    ASSERT_EQ(m.triangles.size(), 2u);
    expectBox(m, {-2, 0, -2}, {2, 0, 2});
    float uvMax = 0.0f, uvMin = 10.0f;
    for (auto& t : m.triangles) {
        EXPECT_TRUE(t.smooth);
        for (auto& n : t.normal) EXPECT_EQ(n, glm::vec3(0, 1, 0));
        for (auto& uv : t.uv) uvMax = std::max({uvMax, uv.x, uv.y}), uvMin = std::min({uvMin, uv.x, uv.y});
        EXPECT_GT(faceNormal(t).y, 0.999);
    }
    EXPECT_EQ(uvMin, 0.0f);
    EXPECT_EQ(uvMax, 4.0f);
    ASSERT_EQ(m.materials.size(), 1u);
    ASSERT_EQ(m.materials[0].texture, 0);
    ASSERT_EQ(m.textures.size(), 1u);
    const MeshTexture& tex = m.textures[0];
    ASSERT_GT(tex.width, 1);
    ASSERT_EQ(tex.rgba.size(), std::size_t(tex.width * tex.height * 4));
    auto texel = [&](int x, int y) { return std::vector<std::uint8_t>(&tex.rgba[std::size_t((y * tex.width + x) * 4)], &tex.rgba[std::size_t((y * tex.width + x) * 4 + 4)]); };
    const int half = tex.width / 2;
    EXPECT_NE(texel(0, 0), texel(half, 0)) << "a checker";
    EXPECT_NE(texel(0, 0), texel(0, half));
    EXPECT_EQ(texel(0, 0), texel(half, half));
}

TEST(MeshLoad, SampleTableHasFourLegsAndAWoodenTop) {
    const TriangleMesh m = load((kSampleModels / "table.glb").string());
    ASSERT_EQ(m.triangles.size(), 5u * 12u);  // the top, then one leg mesh placed by four nodes
    expectBox(m, {-0.6, 0.0, -0.4}, {0.6, 0.75, 0.4});
    ASSERT_EQ(m.materials.size(), 1u);
    const MeshMaterial& wood = m.materials[0];
    EXPECT_GT(wood.baseColor.r, wood.baseColor.g);
    EXPECT_GT(wood.baseColor.g, wood.baseColor.b);
    EXPECT_EQ(wood.metallic, 0.0);
    EXPECT_GT(wood.roughness, 0.0);
    EXPECT_LT(wood.roughness, 1.0);
    int legTriangles = 0;
    for (auto& t : m.triangles) {
        EXPECT_FALSE(t.smooth);
        if (centroid(t).y < 0.7) ++legTriangles;
    }
    EXPECT_GE(legTriangles, 4 * 8);
}

TEST(MeshLoad, SampleRoomFacesInwards) {
    const TriangleMesh m = load((kSampleModels / "room.glb").string());
    ASSERT_EQ(m.triangles.size(), 8u);  // floor and three walls
    expectBox(m, {-3, 0, -3}, {3, 3, 3});
    ASSERT_EQ(m.materials.size(), 2u);
    for (auto& mat : m.materials) {
        EXPECT_NEAR(mat.baseColor.r, mat.baseColor.g, 0.05) << "grey";
        EXPECT_NEAR(mat.baseColor.g, mat.baseColor.b, 0.05) << "grey";
    }
    const glm::dvec3 inside(0, 1.5, 0);
    for (auto& t : m.triangles) {
        EXPECT_TRUE(t.smooth);
        EXPECT_GT(glm::dot(glm::dvec3(t.normal[0]), inside - centroid(t)), 0.0) << "normals face inwards";
        EXPECT_GT(glm::dot(faceNormal(t), inside - centroid(t)), 0.0) << "winding faces inwards";
    }
}

// ---- what the loader refuses -----------------------------------------------------------------------

TEST(MeshLoad, MissingFileIsNamed) {
    GltfLoad r = loadGltf(model("no-such-model.glb"));
    EXPECT_FALSE(r.mesh);
    EXPECT_EQ(r.error, fmt::format("cannot open '{}': No such file or directory", model("no-such-model.glb")));
    r = loadGltf(kModels.string());
    EXPECT_FALSE(r.mesh);
    EXPECT_NE(r.error.find("Is a directory"), std::string::npos) << r.error;
}

TEST(MeshLoad, MalformedFilesCarryTheParsersMessage) {
    ScratchDir dir("malformed");
    GltfLoad r = loadGltf(dir.write("broken.gltf", "{ \"asset\": { \"version\": \"2.0\" }, \"nodes\": [ "));
    EXPECT_FALSE(r.mesh);
    EXPECT_NE(r.error.find("is not a glTF model that can be read: "), std::string::npos) << r.error;
    EXPECT_NE(r.error.find("parse error"), std::string::npos) << "the parser's own words: " << r.error;
    EXPECT_EQ(r.error.find('\n'), std::string::npos);
    // A binary file cut short.
    std::ifstream in(model("box.glb"), std::ios::binary);
    std::string glb((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    r = loadGltf(dir.write("cut.glb", glb.substr(0, glb.size() / 2)));
    EXPECT_FALSE(r.mesh);
    EXPECT_NE(r.error.find("is not a glTF model that can be read: "), std::string::npos) << r.error;
    // A .gltf whose buffer file is missing.
    r = loadGltf(dir.write("nobuffer.gltf", R"({"asset": {"version": "2.0"}, "buffers": [{"uri": "gone.bin", "byteLength": 12}]})"));
    EXPECT_FALSE(r.mesh);
    EXPECT_NE(r.error.find("gone.bin"), std::string::npos) << r.error;
}

TEST(MeshLoad, LinesAreRefused) {
    GltfLoad r = loadGltf(model("lines.glb"));
    EXPECT_FALSE(r.mesh);
    EXPECT_NE(r.error.find("primitive 0 has mode 1 (LINES); only triangles (mode 4) are read"), std::string::npos)
        << r.error;
}

TEST(MeshLoad, RequiredExtensionIsNamed) {
    GltfLoad r = loadGltf(model("extension.glb"));
    EXPECT_FALSE(r.mesh);
    EXPECT_NE(r.error.find("requires the extension 'KHR_draco_mesh_compression', which is not supported"),
              std::string::npos)
        << r.error;
}

TEST(MeshLoad, IgnoredFeaturesAreListed) {
    GltfLoad r = loadGltf(model("ignored.gltf"));
    ASSERT_TRUE(r.mesh) << r.error;
    EXPECT_EQ(r.mesh->triangles.size(), 1u);
    EXPECT_EQ(r.ignored, (std::vector<std::string>{"animations", "skins", "morph targets", "cameras",
                                                   "lights (KHR_lights_punctual)"}));
    EXPECT_TRUE(loadGltf(model("box.glb")).ignored.empty());
}

namespace {
// A .gltf of one triangle-list primitive whose index accessor claims `indices` entries, and
// `instances` nodes placing it; its buffer (a data: URI) holds one triangle only.
std::string claimingGltf(std::uint64_t indices, int instances, const std::string& accessorExtra = "") {
    std::string nodes, roots;
    for (int i = 0; i < instances; ++i) {
        nodes += fmt::format("{}{{\"mesh\": 0}}", i ? ", " : "");
        roots += fmt::format("{}{}", i ? ", " : "", i);
    }
    // 3 floats x 3 positions (36 bytes of zeros, base64) and 3 unsigned shorts.
    return fmt::format(R"({{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [{}]}}], "nodes": [{}],
 "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1}}]}}],
 "buffers": [{{"byteLength": 44, "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAABAAIAAAA="}}],
 "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 6}}],
 "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
               {{"bufferView": 1, "componentType": 5123, "count": {}, "type": "SCALAR"{}}}]}})",
                       roots, nodes, indices, accessorExtra);
}
}  // namespace

namespace {

// A .gltf of one triangle, not indexed, its positions (and texture coordinates, when given) in a
// data: URI, placed by one node with the given fields (`"matrix": [...]`, ...).
std::string base64(const std::string& bytes) {
    static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (std::size_t i = 0; i < bytes.size(); i += 3) {
        std::uint32_t v = std::uint32_t(std::uint8_t(bytes[i])) << 16;
        if (i + 1 < bytes.size()) v |= std::uint32_t(std::uint8_t(bytes[i + 1])) << 8;
        if (i + 2 < bytes.size()) v |= std::uint8_t(bytes[i + 2]);
        out += digits[(v >> 18) & 63];
        out += digits[(v >> 12) & 63];
        out += i + 1 < bytes.size() ? digits[(v >> 6) & 63] : '=';
        out += i + 2 < bytes.size() ? digits[v & 63] : '=';
    }
    return out;
}

template <typename T>
std::string bytesOf(std::initializer_list<T> values) {
    std::string out;
    for (T v : values) out.append(reinterpret_cast<const char*>(&v), sizeof v);
    return out;
}

std::string triangleGltf(const std::string& nodeFields, const std::string& uvBytes = "", int uvComponentType = 0) {
    const std::string positions = bytesOf<float>({0, 0, 0, 1, 0, 0, 0, 1, 1});
    std::string attributes = R"("POSITION": 0)", views = R"({"buffer": 0, "byteOffset": 0, "byteLength": 36})",
                accessors = R"({"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1]})";
    if (!uvBytes.empty()) {
        attributes += R"(, "TEXCOORD_0": 1)";
        views += fmt::format(R"(, {{"buffer": 0, "byteOffset": 36, "byteLength": {}}})", uvBytes.size());
        accessors += fmt::format(R"(, {{"bufferView": 1, "componentType": {}, "normalized": true, "count": 3, "type": "VEC2"}})",
                                 uvComponentType);
    }
    const std::string data = positions + uvBytes;
    return fmt::format(R"({{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
 "nodes": [{{"mesh": 0{}}}], "meshes": [{{"primitives": [{{"attributes": {{{}}}}}]}}],
 "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}],
 "bufferViews": [{}], "accessors": [{}]}})",
                       nodeFields.empty() ? "" : ", " + nodeFields, attributes, data.size(), base64(data), views, accessors);
}

}  // namespace

TEST(MeshLoad, NodeMatricesAreColumnMajor) {
    ScratchDir dir("matrix");
    const glm::dmat4 m = hierarchyMatrix();
    std::string numbers;
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) numbers += fmt::format("{}{}", numbers.empty() ? "" : ", ", m[c][r]);
    const TriangleMesh mesh = load(dir.write("matrix.gltf", triangleGltf("\"matrix\": [" + numbers + "]")));
    ASSERT_EQ(mesh.triangles.size(), 1u);
    const glm::dvec3 local[3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 1}};
    for (int k = 0; k < 3; ++k)
        expectNear(glm::dvec3(mesh.triangles[0].position[std::size_t(k)]), glm::dvec3(m * glm::dvec4(local[k], 1.0)), 1e-5,
                   "a corner placed by the node's matrix");
    EXPECT_FALSE(mesh.triangles[0].smooth) << "no NORMAL";
    // The same placement as translation, rotation and scale (hierarchy.gltf's two nodes in one).
    const TriangleMesh trs = load(dir.write("trs.gltf", triangleGltf(
        R"("translation": [1, 2, 3], "rotation": [0, 0, 0.7071067811865476, 0.7071067811865476], "scale": [2, 0.5, 1])")));
    ASSERT_EQ(trs.triangles.size(), 1u);
    for (int k = 0; k < 3; ++k)
        expectNear(glm::dvec3(trs.triangles[0].position[std::size_t(k)]), glm::dvec3(mesh.triangles[0].position[std::size_t(k)]),
                   1e-5, "TRS and matrix agree");
}

TEST(MeshLoad, NormalizedTextureCoordinatesAreScaled) {
    ScratchDir dir("uv");
    const TriangleMesh bytes = load(dir.write("ubyte.gltf", triangleGltf("", bytesOf<std::uint8_t>({0, 255, 255, 0, 51, 102, 0, 0}), 5121)));
    ASSERT_EQ(bytes.triangles.size(), 1u);
    EXPECT_EQ(bytes.triangles[0].uv[0], glm::vec2(0.0f, 1.0f));
    EXPECT_EQ(bytes.triangles[0].uv[1], glm::vec2(1.0f, 0.0f));
    EXPECT_FLOAT_EQ(bytes.triangles[0].uv[2].x, 0.2f);
    EXPECT_FLOAT_EQ(bytes.triangles[0].uv[2].y, 0.4f);
    const TriangleMesh shorts = load(dir.write("ushort.gltf", triangleGltf("", bytesOf<std::uint16_t>({0, 65535, 65535, 0, 13107, 26214}), 5123)));
    ASSERT_EQ(shorts.triangles.size(), 1u);
    EXPECT_EQ(shorts.triangles[0].uv[1], glm::vec2(1.0f, 0.0f));
    EXPECT_FLOAT_EQ(shorts.triangles[0].uv[2].x, 0.2f);
    // Signed bytes are for quantized models (an extension): refused with the accessor's form.
    GltfLoad r = loadGltf(dir.write("byte.gltf", triangleGltf("", bytesOf<std::int8_t>({0, 127, 127, 0, 0, 0, 0, 0}), 5120)));
    EXPECT_FALSE(r.mesh);
    EXPECT_NE(r.error.find("TEXCOORD_0 is VEC2 of normalized byte"), std::string::npos) << r.error;
}

TEST(MeshLoad, TheClaimingModelIsValidWhenItClaimsOneTriangle) {
    ScratchDir dir("claim");
    GltfLoad r = loadGltf(dir.write("one.gltf", claimingGltf(3, 2)));
    ASSERT_TRUE(r.mesh) << r.error;
    EXPECT_EQ(r.mesh->triangles.size(), 2u) << "one triangle, placed by two nodes";
    expectNear(glm::dvec3(r.mesh->triangles[0].position[1]), {1, 0, 0}, 0.0, "the data: URI's second corner");
}

TEST(MeshLoad, MoreThanSixteenMillionTrianglesAreRefusedWithTheirCount) {
    ScratchDir dir("limit");
    GltfLoad r = loadGltf(dir.write("many.gltf", claimingGltf(3 * 8'000'001ull, 2)));
    EXPECT_FALSE(r.mesh);
    EXPECT_EQ(r.triangles, 16'000'002u);
    EXPECT_NE(r.error.find("has 16000002 triangles; at most 16000000 are supported"), std::string::npos) << r.error;
    // Exactly at the limit it is the accessor that is wrong (it reaches past its data), not the count.
    r = loadGltf(dir.write("limit.gltf", claimingGltf(3 * 8'000'000ull, 2)));
    EXPECT_FALSE(r.mesh);
    EXPECT_EQ(r.error.find("at most"), std::string::npos) << r.error;
    EXPECT_NE(r.error.find("reaches past the end"), std::string::npos) << r.error;
}

TEST(MeshLoad, LargeModelsReportTheirProgress) {
    ScratchDir dir("progress");
    // kGltfProgressTriangles triangles, each of the same three corners: indices 0 1 2 repeated.
    const std::uint64_t triangles = kGltfProgressTriangles;
    std::string bin(36, '\0');
    const float one = 1.0f;
    std::memcpy(&bin[12], &one, 4);  // (1, 0, 0)
    std::memcpy(&bin[28], &one, 4);  // (0, 1, 0)
    for (std::uint64_t t = 0; t < triangles; ++t)
        for (std::uint16_t i : {0, 1, 2}) bin.append(reinterpret_cast<const char*>(&i), 2);
    dir.write("big.bin", bin);
    const std::string path = dir.write("big.gltf", fmt::format(R"({{"asset": {{"version": "2.0"}},
 "nodes": [{{"mesh": 0}}], "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1}}]}}],
 "buffers": [{{"byteLength": {}, "uri": "big.bin"}}],
 "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": {}}}],
 "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
               {{"bufferView": 1, "componentType": 5123, "count": {}, "type": "SCALAR"}}]}})",
                                                                bin.size(), bin.size() - 36, 3 * triangles));
    std::vector<double> seen;
    std::string named;
    setGltfProgress([&](const std::string& p, double fraction) {
        named = p;
        seen.push_back(fraction);
    });
    GltfLoad r = loadGltf(path);
    GltfLoad small = loadGltf(model("box.glb"));
    setGltfProgress({});
    ASSERT_TRUE(r.mesh) << r.error;
    EXPECT_EQ(r.mesh->triangles.size(), triangles) << "no scene: the root nodes";
    EXPECT_EQ(named, path);
    ASSERT_GE(seen.size(), 10u) << "reported as it goes";
    EXPECT_EQ(seen.front(), 0.0);
    EXPECT_EQ(seen.back(), 1.0);
    EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
    EXPECT_LE(seen.size(), 102u) << "in hundredths at most";
    ASSERT_TRUE(small.mesh);
}

TEST(MeshLoad, SparseAccessorsAndBadIndicesAreRefused) {
    ScratchDir dir("sparse");
    const std::string sparse = R"(, "sparse": {"count": 1, "indices": {"bufferView": 1, "componentType": 5123}, "values": {"bufferView": 1}})";
    GltfLoad r = loadGltf(dir.write("sparse.gltf", claimingGltf(3, 1, sparse)));
    EXPECT_FALSE(r.mesh);
    EXPECT_NE(r.error.find("accessor 1 is sparse; sparse accessors are not supported"), std::string::npos) << r.error;
}

// ---- the scene language's `mesh` -----------------------------------------------------------------------

TEST(MeshScene, MeshesAreLoadedWithTheirTransformsInOrder) {
    const std::string file = quoted(model("hierarchy.gltf"));
    LoadResult r = sceneWith("mesh a { file " + file + "  scale 3 2 1  rotate 0 1 0 30  translate 0 -1 0 }\n" +
                             "mesh b { file " + file + "  material paint  translate 0 -1 0  scale 2 }\n" +
                             "bounds { min -20 -20 -20  max 20 20 20 }\n");
    ASSERT_TRUE(r.ok()) << errors(r).front();
    ASSERT_EQ(r.scene->meshes.size(), 2u);
    const Mesh& a = r.scene->meshes[0];
    EXPECT_EQ(a.name, "a");
    EXPECT_EQ(a.file, model("hierarchy.gltf"));
    EXPECT_EQ(a.material, -1) << "the glTF's own materials";
    EXPECT_EQ(a.loc.line, 4);
    const glm::dmat4 sceneA = glm::translate(glm::dmat4(1.0), glm::dvec3(0, -1, 0)) *
                              glm::rotate(glm::dmat4(1.0), glm::radians(30.0), glm::dvec3(0, 1, 0)) *
                              glm::scale(glm::dmat4(1.0), glm::dvec3(3, 2, 1));
    for (int c = 0; c < 4; ++c) expectNear(glm::dvec3(a.transform[c]), glm::dvec3(sceneA[c]), 1e-12, "Mesh::transform");
    ASSERT_TRUE(a.model);
    expectHierarchyTriangle(*a.model, sceneA * hierarchyMatrix());
    const Mesh& b = r.scene->meshes[1];
    EXPECT_EQ(b.material, 0) << "material paint";
    const glm::dmat4 sceneB = glm::scale(glm::dmat4(1.0), glm::dvec3(2)) *
                              glm::translate(glm::dmat4(1.0), glm::dvec3(0, -1, 0));
    ASSERT_TRUE(b.model);
    expectHierarchyTriangle(*b.model, sceneB * hierarchyMatrix());
    EXPECT_TRUE(warnings(r).empty()) << warnings(r).front();
}

TEST(MeshScene, PathsAreRelativeToTheSceneFileAndTextToTheCurrentDirectory) {
    ScratchDir dir("paths");
    fs::create_directories(dir.path / "scenes" / "models");
    fs::copy_file(model("quad.glb"), dir.path / "scenes" / "models" / "floor.glb");
    const std::string text = kHead + "mesh floor { file \"models/floor.glb\" material paint }\n";
    const std::string path = dir.write("scenes/floor.scene", text);
    LoadResult fromFile = loadSceneFile(path);
    ASSERT_TRUE(fromFile.ok()) << errors(fromFile).front();
    EXPECT_EQ(fromFile.scene->meshes[0].model->triangles.size(), 2u);
    EXPECT_EQ(fromFile.scene->meshes[0].file, "models/floor.glb") << "as written";
    // The same text without a file: the current directory.
    LoadResult elsewhere = parseSceneText(text, "floor.scene");
    ASSERT_EQ(errors(elsewhere).size(), 1u);
    EXPECT_TRUE(startsWith(errors(elsewhere)[0], "floor.scene:3:19: error: mesh 'floor': cannot open 'models/floor.glb'"))
        << errors(elsewhere)[0];
    {
        InDirectory in(dir.path / "scenes");
        LoadResult here = parseSceneText(text, "floor.scene");
        EXPECT_TRUE(here.ok());
    }
    // An absolute path as it is.
    LoadResult absolute = parseSceneText(kHead + "mesh floor { file " + quoted(model("quad.glb")) + " material paint }\n",
                                         "t.scene");
    EXPECT_TRUE(absolute.ok());
}

TEST(MeshScene, CommandsFindTheModelsBesideTheScene) {
    ScratchDir dir("commands");
    fs::create_directories(dir.path / "models");
    fs::copy_file(model("box.glb"), dir.path / "models" / "box.glb");
    const std::string scene = dir.write("box.scene", "camera { eye 0 1 3 target 0 0 0 }\n" + kHead +
                                                         "mesh box { file \"models/box.glb\"  material paint  rotate 0 1 0 45  translate 0 0.5 0 }\n");
    // Run from elsewhere, so that only the scene's directory can resolve the path.
    const test::RunResult check = test::runCaustica("check '" + scene + "'");
    EXPECT_EQ(check.exitCode, 0) << check.output;
    const test::RunResult format = test::runCaustica("format '" + scene + "'");
    EXPECT_EQ(format.exitCode, 0) << format.output;
    EXPECT_NE(format.output.find("mesh box { file \"models/box.glb\" material paint rotate 0 1 0 45 translate 0 0.5 0 }"),
              std::string::npos)
        << format.output;
    fs::remove(dir.path / "models" / "box.glb");
    const test::RunResult missing = test::runCaustica("check '" + scene + "'");
    EXPECT_EQ(missing.exitCode, 2);
    EXPECT_NE(missing.output.find(scene + ":4:17: error: mesh 'box': cannot open '" + (dir.path / "models/box.glb").string() + "'"),
              std::string::npos) << missing.output;
}

TEST(MeshScene, FormatKeepsMeshBlocksAndTheyReadBackTheSame) {
    const std::string text = kHead + "mesh b {  translate 1 0 0 rotate 0 1 0 30\n material paint file " +
                             quoted(model("box.glb")) + " scale 2 }\n";
    const std::string formatted = formatSceneText(text, "t.scene");
    EXPECT_NE(formatted.find("mesh b { file " + quoted(model("box.glb")) +
                             " material paint translate 1 0 0 rotate 0 1 0 30 scale 2 }"),
              std::string::npos)
        << formatted;
    LoadResult a = parseSceneText(text, "t.scene"), b = parseSceneText(formatted, "t.scene");
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a.scene->meshes[0].transform, b.scene->meshes[0].transform);
    EXPECT_EQ(a.scene->meshes[0].file, b.scene->meshes[0].file);
    EXPECT_EQ(formatSceneText(formatted, "t.scene"), formatted);
}

TEST(MeshScene, ErrorsAreLocatedAtTheFileWithTheLoadersWords) {
    struct Case {
        std::string meshes;
        std::string error;  // the first error, as printed (the start of it)
    };
    const std::vector<Case> cases = {
        {"mesh m { file " + quoted(model("gone.glb")) + " }",
         "t.scene:4:15: error: mesh 'm': cannot open '" + model("gone.glb") + "': No such file or directory"},
        {"mesh m { file " + quoted(model("lines.glb")) + " }",
         "t.scene:4:15: error: mesh 'm': '" + model("lines.glb") + "': mesh 0 ('segment') primitive 0 has mode 1 (LINES)"},
        {"mesh m { file " + quoted(model("extension.glb")) + " }",
         "t.scene:4:15: error: mesh 'm': '" + model("extension.glb") +
             "': it requires the extension 'KHR_draco_mesh_compression', which is not supported"},
        {"mesh m { file " + quoted(model("box.glb")) + " material glass }",
         "t.scene:4:" + std::to_string(15 + model("box.glb").size() + 2 + 10) +
             ": error: mesh 'm': material 'glass' is transparent (it has 'ior'); a mesh is opaque and takes an opaque material"},
        {"mesh m { file " + quoted(model("box.glb")) + " material wood }",
         "t.scene:4:" + std::to_string(15 + model("box.glb").size() + 2 + 10) + ": error: undefined material 'wood'"},
        {"mesh m { flie " + quoted(model("box.glb")) + " }",
         "t.scene:4:1: error: mesh 'm' is missing 'file'"},
        {"mesh m { file " + quoted(model("box.glb")) + " translat 1 0 0 }",
         "t.scene:4:" + std::to_string(15 + model("box.glb").size() + 3) +
             ": error: unknown keyword 'translat' in 'mesh'; did you mean 'translate'?"},
        {"mesh m { file \"models/box.glb }", "t.scene:4:15: error: unterminated string"},
        {"mesh m { file models }", "t.scene:4:10: error: 'file' takes one string in double quotes"},
        {"mesh m { file \"\" }", "t.scene:4:15: error: mesh 'm': 'file' must not be empty"},
        {"mesh m { file " + quoted(model("box.glb")) + " scale 0 }", "t.scene:4:"},
        {"mesh lens { file " + quoted(model("box.glb")) + " }",
         "t.scene:4:6: error: duplicate name 'lens': object 'lens' is defined at 3:1 (objects and meshes share their names)"},
        {"mesh m { file " + quoted(model("box.glb")) + " }\nmesh m { file " + quoted(model("box.glb")) + " }",
         "t.scene:5:6: error: duplicate mesh 'm' (first defined at 4:1)"},
        {"mesh { file " + quoted(model("box.glb")) + " }", "t.scene:4:1: error: 'mesh' needs a name"},
        {"mesh m { file " + quoted(model("box.glb")) + " radius 1 \"x\" }", "t.scene:4:"},
    };
    for (const Case& c : cases) {
        LoadResult r = sceneWith(c.meshes);
        EXPECT_FALSE(r.ok()) << c.meshes;
        const std::vector<std::string> e = errors(r);
        ASSERT_FALSE(e.empty()) << c.meshes;
        EXPECT_TRUE(std::any_of(e.begin(), e.end(), [&](const std::string& s) { return startsWith(s, c.error); }))
            << c.meshes << "\nexpected: " << c.error << "\ngot:      " << e.front();
    }
}

TEST(MeshScene, TheModelsErrorsComeWithTheStatementsOwn) {
    LoadResult r = sceneWith("mesh m { file " + quoted(model("lines.glb")) + " material wood }");
    const std::vector<std::string> e = errors(r);
    ASSERT_EQ(e.size(), 2u);
    EXPECT_NE(e[0].find("mode 1 (LINES)"), std::string::npos) << e[0];
    EXPECT_NE(e[1].find("undefined material 'wood'"), std::string::npos) << e[1];
}

TEST(MeshScene, UnterminatedStringIsOneLocatedError) {
    LoadResult r = sceneWith("mesh m { file \"models/box.glb\n material paint }");
    EXPECT_EQ(errors(r), std::vector<std::string>{"t.scene:4:15: error: unterminated string: it needs its closing '\"' on the same line"});
    // Where a keyword belongs, too: the lexer's error only.
    r = parseSceneText(kHead + "\"abc\r\n", "t.scene");
    EXPECT_EQ(errors(r), std::vector<std::string>{"t.scene:3:1: error: unterminated string: it needs its closing '\"' on the same line"});
}

TEST(MeshScene, IgnoredFeaturesAreOneWarningPerMesh) {
    const std::string file = quoted(model("ignored.gltf"));
    LoadResult r = sceneWith("mesh a { file " + file + " material paint }\nmesh b { file " + file + " material paint }\n");
    ASSERT_TRUE(r.ok()) << errors(r).front();
    const std::string list = "has what a mesh does not read, ignored: animations, skins, morph targets, cameras, "
                             "lights (KHR_lights_punctual)";
    EXPECT_EQ(warnings(r), (std::vector<std::string>{
                               "t.scene:4:15: warning: mesh 'a': '" + model("ignored.gltf") + "' " + list,
                               "t.scene:5:15: warning: mesh 'b': '" + model("ignored.gltf") + "' " + list}));
}

TEST(MeshScene, StringsAreTokensWithLocations) {
    TokenList t = tokenize("file \"a b/c.glb\" 2\n\"é\"", "t.scene");
    ASSERT_TRUE(t.diagnostics.empty());
    ASSERT_EQ(t.tokens.size(), 5u);
    EXPECT_EQ(t.tokens[1].kind, TokenKind::String);
    EXPECT_EQ(t.tokens[1].text, "a b/c.glb");
    EXPECT_EQ(t.tokens[1].loc.column, 6);
    EXPECT_EQ(t.tokens[2].loc.column, 18);
    EXPECT_EQ(t.tokens[3].text, "é");
    EXPECT_EQ(t.tokens[3].loc.line, 2);
    LoadResult r = parseSceneText("\"x\" " + kHead, "t.scene");
    EXPECT_TRUE(startsWith(errors(r).front(), "t.scene:1:1: error: expected a keyword, got string \"x\"")) << errors(r).front();
    r = parseSceneText(kHead + "object o { material paint sphere { center 0 0 0 radius \"1\" } }", "t.scene");
    EXPECT_TRUE(startsWith(errors(r).front(), "t.scene:3:56: error: 'radius' takes numbers, got the string \"1\""))
        << errors(r).front();
}

TEST(MeshScene, OverridesSetAMeshsMaterialAndTransform) {
    const std::string text = kHead + "mesh m { file " + quoted(model("box.glb")) + " translate 0 1 0 }\n";
    LoadResult r = parseSceneText(text, "t.scene",
                                  {setArgument("mesh.m.material=paint"), setArgument("mesh.m.translate=2,0,0"),
                                   setArgument("mesh.m.scale=3")});
    ASSERT_TRUE(r.ok()) << errors(r).front();
    const Mesh& m = r.scene->meshes[0];
    EXPECT_EQ(m.material, 0);
    // The translate replaced, the scale added after it.
    const glm::dmat4 expected = glm::scale(glm::dmat4(1.0), glm::dvec3(3)) * glm::translate(glm::dmat4(1.0), glm::dvec3(2, 0, 0));
    EXPECT_EQ(m.transform, expected);
    expectBox(*m.model, glm::dvec3(4.5, -1.5, -1.5), glm::dvec3(7.5, 1.5, 1.5));
    r = parseSceneText(text, "t.scene", {setArgument("mesh.m.material=glass")});
    ASSERT_EQ(errors(r).size(), 1u);
    EXPECT_TRUE(startsWith(errors(r)[0], "--set mesh.m.material=glass: error: mesh 'm': material 'glass' is transparent"))
        << errors(r)[0];
    r = parseSceneText(text, "t.scene", {setArgument("mesh.n.scale=2")});
    EXPECT_EQ(errors(r), std::vector<std::string>{"--set mesh.n.scale=2: error: no mesh 'n' (meshes: m)"});
    r = parseSceneText(text, "t.scene", {setArgument("mesh.m.file=x")});
    ASSERT_EQ(errors(r).size(), 1u);
    EXPECT_NE(errors(r)[0].find("mesh 'm' has no 'file'"), std::string::npos) << errors(r)[0];
}

TEST(MeshScene, AMeshOutsideTheBoundsIsWarnedOf) {
    const std::string mesh = "mesh m { file " + quoted(model("box.glb")) + " material paint translate 0 0 ";
    LoadResult inside = sceneWith("bounds { min -2 -2 -2 max 2 2 2 }\n" + mesh + "1.9 }\n");
    ASSERT_TRUE(inside.ok());
    EXPECT_TRUE(warnings(inside).empty()) << warnings(inside).front();
    LoadResult outside = sceneWith("bounds { min -2 -2 -2 max 2 2 2 }\n" + mesh + "2.6 }\n");
    ASSERT_TRUE(outside.ok());
    EXPECT_EQ(warnings(outside), std::vector<std::string>{
                                     "t.scene:5:1: warning: mesh 'm' lies entirely outside the scene's bounds (min -2 -2 -2 "
                                     "max 2 2 2): it is not drawn"});
}
