// glTF 2.0 models -> triangle meshes in world space (caustica/dsl/gltf.hpp).
//
// tinygltf (Debian's shared build, with stb_image for the images) parses the JSON, the binary
// chunk, the buffers and the images, data: URIs included; everything after that is read here and
// checked before it is used: indices into the model's arrays, accessor ranges inside their buffers,
// component types, the node hierarchy (each node at most one parent, so no cycles).
#include "caustica/dsl/gltf.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>

#include <fmt/format.h>
#include <tiny_gltf.h>

namespace caustica {

namespace {

namespace fs = std::filesystem;

struct GltfError {
    std::string message;
};

GltfProgress& progressHook() {
    static GltfProgress hook;
    return hook;
}

// ---- files -------------------------------------------------------------------------------------

// Reads a whole regular file; false with `error` set otherwise ("cannot open 'x': ...").
bool readFileBytes(const std::string& path, std::vector<unsigned char>& bytes, std::string& error) {
    std::error_code ec;
    const fs::file_status status = fs::status(path, ec);
    if (!fs::exists(status) || ec) {
        error = fmt::format("cannot open '{}': {}", path, fs::exists(status) || (ec && ec != std::errc::no_such_file_or_directory)
                                                                ? ec.message()
                                                                : std::strerror(ENOENT));
        return false;
    }
    if (fs::is_directory(status)) {
        error = fmt::format("cannot open '{}': {}", path, std::strerror(EISDIR));
        return false;
    }
    if (!fs::is_regular_file(status)) {
        error = fmt::format("cannot read '{}': not a regular file", path);
        return false;
    }
    const std::uintmax_t size = fs::file_size(path, ec);
    if (ec) {
        error = fmt::format("cannot read '{}': {}", path, ec.message());
        return false;
    }
    if (size > kMaxGltfFileBytes) {
        error = fmt::format("cannot read '{}': file too large (more than {} MiB)", path, kMaxGltfFileBytes >> 20);
        return false;
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        error = fmt::format("cannot open '{}': {}", path, std::strerror(errno));
        return false;
    }
    bytes.resize(static_cast<std::size_t>(size));
    in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size));
    if (in.gcount() != static_cast<std::streamsize>(size)) {
        error = fmt::format("cannot read '{}': it ended early", path);
        return false;
    }
    return true;
}

// The file system as tinygltf sees it for the buffers and images a .gltf names: no shell
// expansion of their URIs (tinygltf's own callback runs wordexp on them), regular files only,
// the size limit.
bool fileExists(const std::string& path, void*) {
    std::error_code ec;
    return fs::is_regular_file(path, ec);
}
std::string expandFilePath(const std::string& path, void*) { return path; }
bool readWholeFile(std::vector<unsigned char>* out, std::string* err, const std::string& path, void*) {
    std::string error;
    if (readFileBytes(path, *out, error)) return true;
    if (err) *err += error + "\n";
    return false;
}
bool writeWholeFile(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
    if (err) *err += "writing is not supported\n";
    return false;
}

// tinygltf's messages are lines ending in '\n'; one line of them, joined by "; ".
std::string oneLine(const std::string& text) {
    std::string out;
    std::size_t start = 0;
    while (start < text.size()) {
        std::size_t end = text.find('\n', start);
        if (end == std::string::npos) end = text.size();
        std::string line = text.substr(start, end - start);
        while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '.')) line.pop_back();
        while (!line.empty() && line.front() == ' ') line.erase(line.begin());
        if (!line.empty()) out += (out.empty() ? "" : "; ") + line;
        start = end + 1;
    }
    for (char& c : out)
        if (static_cast<unsigned char>(c) < 0x20) c = ' ';
    return out.empty() ? std::string("no reason given") : out;
}

// ---- accessors -----------------------------------------------------------------------------------

int componentBytes(int componentType) {
    switch (componentType) {
        case TINYGLTF_COMPONENT_TYPE_BYTE:
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
        case TINYGLTF_COMPONENT_TYPE_SHORT:
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
        case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
        default: return 0;
    }
}

const char* componentName(int componentType) {
    switch (componentType) {
        case TINYGLTF_COMPONENT_TYPE_BYTE: return "byte";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return "unsigned byte";
        case TINYGLTF_COMPONENT_TYPE_SHORT: return "short";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return "unsigned short";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return "unsigned int";
        case TINYGLTF_COMPONENT_TYPE_FLOAT: return "float";
        default: return "unknown";
    }
}

int typeComponents(int type) {
    switch (type) {
        case TINYGLTF_TYPE_SCALAR: return 1;
        case TINYGLTF_TYPE_VEC2: return 2;
        case TINYGLTF_TYPE_VEC3: return 3;
        case TINYGLTF_TYPE_VEC4: return 4;
        default: return 0;
    }
}

const char* typeName(int type) {
    switch (type) {
        case TINYGLTF_TYPE_SCALAR: return "SCALAR";
        case TINYGLTF_TYPE_VEC2: return "VEC2";
        case TINYGLTF_TYPE_VEC3: return "VEC3";
        case TINYGLTF_TYPE_VEC4: return "VEC4";
        case TINYGLTF_TYPE_MAT2: return "MAT2";
        case TINYGLTF_TYPE_MAT3: return "MAT3";
        case TINYGLTF_TYPE_MAT4: return "MAT4";
        default: return "unknown";
    }
}

const char* modeName(int mode) {
    switch (mode) {
        case TINYGLTF_MODE_POINTS: return "POINTS";
        case TINYGLTF_MODE_LINE: return "LINES";
        case TINYGLTF_MODE_LINE_LOOP: return "LINE_LOOP";
        case TINYGLTF_MODE_LINE_STRIP: return "LINE_STRIP";
        case TINYGLTF_MODE_TRIANGLE_STRIP: return "TRIANGLE_STRIP";
        case TINYGLTF_MODE_TRIANGLE_FAN: return "TRIANGLE_FAN";
        default: return "unknown";
    }
}

// One accessor's elements, checked to lie inside their buffer. `data` is null for an accessor
// without a buffer view (all zeros, as the specification says).
struct AccessorView {
    const unsigned char* data = nullptr;
    std::size_t stride = 0;
    std::size_t count = 0;
    int componentType = 0;
    int components = 0;
    bool normalized = false;

    double component(std::size_t element, int c) const {
        if (!data) return 0.0;
        const unsigned char* p = data + element * stride + std::size_t(c) * std::size_t(componentBytes(componentType));
        switch (componentType) {
            case TINYGLTF_COMPONENT_TYPE_FLOAT: {
                float f;
                std::memcpy(&f, p, sizeof f);
                return f;
            }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? p[0] / 255.0 : p[0];
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
                std::uint16_t v;
                std::memcpy(&v, p, sizeof v);
                return normalized ? v / 65535.0 : v;
            }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
                std::uint32_t v;
                std::memcpy(&v, p, sizeof v);
                return v;
            }
            default: return 0.0;
        }
    }
    std::uint32_t index(std::size_t element) const {
        if (!data) return 0;
        const unsigned char* p = data + element * stride;
        switch (componentType) {
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return p[0];
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
                std::uint16_t v;
                std::memcpy(&v, p, sizeof v);
                return v;
            }
            default: {
                std::uint32_t v;
                std::memcpy(&v, p, sizeof v);
                return v;
            }
        }
    }
};

// ---- the model -----------------------------------------------------------------------------------

struct Instance {
    int mesh = -1;
    glm::dmat4 matrix{1.0};  // mesh -> world: the scene's transform after the node's global one
};

class Converter {
public:
    Converter(const tinygltf::Model& model, const glm::dmat4& transform) : m_(model), transform_(transform) {}

    std::vector<std::string> ignoredFeatures() const {
        std::vector<std::string> ignored;
        if (!m_.animations.empty()) ignored.push_back("animations");
        bool skins = !m_.skins.empty();
        for (auto& n : m_.nodes) skins = skins || n.skin >= 0;
        if (skins) ignored.push_back("skins");
        bool morphs = false;
        for (auto& mesh : m_.meshes) {
            morphs = morphs || !mesh.weights.empty();
            for (auto& p : mesh.primitives) morphs = morphs || !p.targets.empty();
        }
        for (auto& n : m_.nodes) morphs = morphs || !n.weights.empty();
        if (morphs) ignored.push_back("morph targets");
        bool cameras = !m_.cameras.empty();
        for (auto& n : m_.nodes) cameras = cameras || n.camera >= 0;
        if (cameras) ignored.push_back("cameras");
        bool lights = !m_.lights.empty() || uses("KHR_lights_punctual");
        if (lights) ignored.push_back("lights (KHR_lights_punctual)");
        for (auto& e : m_.extensionsUsed)
            if (e != "KHR_lights_punctual") ignored.push_back(fmt::format("extension '{}'", e));
        return ignored;
    }

    void checkRequiredExtensions() const {
        if (m_.extensionsRequired.empty()) return;
        std::string names;
        for (auto& e : m_.extensionsRequired) names += fmt::format("{}'{}'", names.empty() ? "" : ", ", e);
        bool one = m_.extensionsRequired.size() == 1;
        throw GltfError{fmt::format("it requires the extension{} {}, which {} not supported (no required extension is)",
                                    one ? "" : "s", names, one ? "is" : "are")};
    }

    // Every primitive of every mesh: triangles, with a position accessor of the right form.
    void checkPrimitives() const {
        for (std::size_t i = 0; i < m_.meshes.size(); ++i) {
            const auto& mesh = m_.meshes[i];
            for (std::size_t j = 0; j < mesh.primitives.size(); ++j) {
                const int mode = mesh.primitives[j].mode;
                if (mode == -1 || mode == TINYGLTF_MODE_TRIANGLES) continue;
                throw GltfError{fmt::format("{} primitive {} has mode {} ({}); only triangles (mode 4) are read",
                                            meshLabel(int(i)), j, mode, modeName(mode))};
            }
        }
    }

    // The instances of meshes in the scene that is shown, in depth-first order.
    std::vector<Instance> instances() {
        std::vector<int> roots;
        if (!m_.scenes.empty()) {
            int scene = m_.defaultScene >= 0 ? m_.defaultScene : 0;
            if (scene >= int(m_.scenes.size()))
                throw GltfError{fmt::format("its default scene {} does not exist (it has {} scene{})", scene,
                                            m_.scenes.size(), m_.scenes.size() == 1 ? "" : "s")};
            roots = m_.scenes[std::size_t(scene)].nodes;
        } else {
            std::vector<bool> child(m_.nodes.size(), false);
            for (auto& n : m_.nodes)
                for (int c : n.children)
                    if (c >= 0 && c < int(m_.nodes.size())) child[std::size_t(c)] = true;
            for (std::size_t i = 0; i < m_.nodes.size(); ++i)
                if (!child[i]) roots.push_back(int(i));
        }
        visited_.assign(m_.nodes.size(), false);
        std::vector<Instance> out;
        for (int r : roots) visit(r, transform_, out);
        return out;
    }

    std::uint64_t countTriangles(const std::vector<Instance>& instances) const {
        std::uint64_t total = 0;
        for (const Instance& inst : instances) {
            for (const auto& p : m_.meshes[std::size_t(inst.mesh)].primitives) {
                auto pos = p.attributes.find("POSITION");
                if (pos == p.attributes.end()) continue;  // nothing to draw, as the specification says
                int counted = p.indices >= 0 ? p.indices : pos->second;
                if (counted < 0 || counted >= int(m_.accessors.size()))
                    throw GltfError{fmt::format("{} refers to accessor {}, which does not exist",
                                                meshLabel(inst.mesh), counted)};
                const std::uint64_t n = m_.accessors[std::size_t(counted)].count / 3;
                total = n > std::numeric_limits<std::uint64_t>::max() - total ? std::numeric_limits<std::uint64_t>::max()
                                                                              : total + n;
            }
        }
        return total;
    }

    // The accessors the triangles are counted from lie inside their buffers (before room is made
    // for the triangles they claim).
    void checkCountedAccessors(const std::vector<Instance>& instances) const {
        for (const Instance& inst : instances) {
            const auto& primitives = m_.meshes[std::size_t(inst.mesh)].primitives;
            for (std::size_t j = 0; j < primitives.size(); ++j) {
                const auto& p = primitives[j];
                auto pos = p.attributes.find("POSITION");
                if (pos == p.attributes.end()) continue;
                const std::string what = fmt::format("{} primitive {}", meshLabel(inst.mesh), j);
                accessor(pos->second, what + " POSITION");
                if (p.indices >= 0) accessor(p.indices, what + " indices");
            }
        }
    }

    // `progress` (may be empty) is told the fraction of the `triangles` built, in hundredths.
    TriangleMesh build(const std::vector<Instance>& instances, std::uint64_t triangles,
                       const std::function<void(double)>& progress) {
        TriangleMesh out;
        for (std::size_t i = 0; i < m_.materials.size(); ++i) out.materials.push_back(material(int(i), out));
        out.triangles.reserve(static_cast<std::size_t>(triangles));
        if (progress) {
            progress_ = &progress;
            progressStep_ = std::max<std::uint64_t>(1, triangles / 100);
            progressTotal_ = triangles;
            progress(0.0);
        }
        for (const Instance& inst : instances) {
            const auto& mesh = m_.meshes[std::size_t(inst.mesh)];
            for (std::size_t j = 0; j < mesh.primitives.size(); ++j) primitive(inst, int(j), out);
        }
        if (progress) progress(1.0);
        progress_ = nullptr;
        if (out.materials.empty()) out.materials.push_back(MeshMaterial{});
        if (out.triangles.empty()) throw GltfError{"its scene has no triangles"};
        glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
        for (const MeshTriangle& t : out.triangles)
            for (const glm::vec3& p : t.position) {
                lo = glm::min(lo, glm::dvec3(p));
                hi = glm::max(hi, glm::dvec3(p));
            }
        out.boxMin = lo;
        out.boxMax = hi;
        return out;
    }

    bool ignoresOtherTexCoords() const { return otherTexCoord_; }

private:
    bool uses(const std::string& extension) const {
        return std::find(m_.extensionsUsed.begin(), m_.extensionsUsed.end(), extension) != m_.extensionsUsed.end();
    }

    std::string meshLabel(int mesh) const {
        const std::string& name = m_.meshes[std::size_t(mesh)].name;
        return name.empty() ? fmt::format("mesh {}", mesh) : fmt::format("mesh {} ('{}')", mesh, name);
    }

    static glm::dmat4 localMatrix(const tinygltf::Node& n, int index) {
        if (n.matrix.size() == 16) {
            glm::dmat4 m;
            for (int c = 0; c < 4; ++c)
                for (int r = 0; r < 4; ++r) m[c][r] = n.matrix[std::size_t(c * 4 + r)];  // column-major, as glTF
            return m;
        }
        if (!n.matrix.empty()) throw GltfError{fmt::format("node {} has a matrix of {} numbers, not 16", index, n.matrix.size())};
        glm::dmat4 t(1.0), r(1.0), s(1.0);
        if (n.translation.size() == 3) {
            t[3] = glm::dvec4(n.translation[0], n.translation[1], n.translation[2], 1.0);
        } else if (!n.translation.empty()) {
            throw GltfError{fmt::format("node {} has a translation of {} numbers, not 3", index, n.translation.size())};
        }
        if (n.rotation.size() == 4) {
            // A unit quaternion (x, y, z, w); normalised here, as readers do.
            glm::dvec4 q(n.rotation[0], n.rotation[1], n.rotation[2], n.rotation[3]);
            const double len = glm::length(q);
            if (!(len > 0.0) || !std::isfinite(len))
                throw GltfError{fmt::format("node {} has a rotation that is not a unit quaternion", index)};
            q /= len;
            const double x = q.x, y = q.y, z = q.z, w = q.w;
            r[0] = glm::dvec4(1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w), 0.0);
            r[1] = glm::dvec4(2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w), 0.0);
            r[2] = glm::dvec4(2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y), 0.0);
        } else if (!n.rotation.empty()) {
            throw GltfError{fmt::format("node {} has a rotation of {} numbers, not 4", index, n.rotation.size())};
        }
        if (n.scale.size() == 3) {
            s[0][0] = n.scale[0];
            s[1][1] = n.scale[1];
            s[2][2] = n.scale[2];
        } else if (!n.scale.empty()) {
            throw GltfError{fmt::format("node {} has a scale of {} numbers, not 3", index, n.scale.size())};
        }
        return t * r * s;
    }

    void visit(int index, const glm::dmat4& parent, std::vector<Instance>& out) {
        if (index < 0 || index >= int(m_.nodes.size()))
            throw GltfError{fmt::format("its scene refers to node {}, which does not exist", index)};
        if (visited_[std::size_t(index)])
            throw GltfError{fmt::format("node {} has more than one parent (or is its own ancestor)", index)};
        visited_[std::size_t(index)] = true;
        const tinygltf::Node& n = m_.nodes[std::size_t(index)];
        const glm::dmat4 global = parent * localMatrix(n, index);
        if (n.mesh >= int(m_.meshes.size()))
            throw GltfError{fmt::format("node {} refers to mesh {}, which does not exist", index, n.mesh)};
        if (n.mesh >= 0) out.push_back({n.mesh, global});
        for (int c : n.children) visit(c, global, out);
    }

    AccessorView accessor(int index, const std::string& what) const {
        if (index < 0 || index >= int(m_.accessors.size()))
            throw GltfError{fmt::format("{} refers to accessor {}, which does not exist", what, index)};
        const tinygltf::Accessor& a = m_.accessors[std::size_t(index)];
        const std::string label = fmt::format("{}: accessor {}", what, index);
        if (a.sparse.isSparse) throw GltfError{label + " is sparse; sparse accessors are not supported"};
        AccessorView v;
        v.count = a.count;
        v.componentType = a.componentType;
        v.components = typeComponents(a.type);
        v.normalized = a.normalized;
        const int bytes = componentBytes(a.componentType);
        if (bytes == 0 || v.components == 0)
            throw GltfError{fmt::format("{} has the unsupported form {} of component type {}", label, typeName(a.type),
                                        a.componentType)};
        if (a.bufferView < 0) return v;  // zeros
        if (a.bufferView >= int(m_.bufferViews.size()))
            throw GltfError{fmt::format("{} refers to buffer view {}, which does not exist", label, a.bufferView)};
        const tinygltf::BufferView& bv = m_.bufferViews[std::size_t(a.bufferView)];
        if (bv.buffer < 0 || bv.buffer >= int(m_.buffers.size()))
            throw GltfError{fmt::format("{}: buffer view {} refers to buffer {}, which does not exist", label,
                                        a.bufferView, bv.buffer)};
        const std::vector<unsigned char>& data = m_.buffers[std::size_t(bv.buffer)].data;
        const std::uint64_t element = std::uint64_t(bytes) * std::uint64_t(v.components);
        const std::uint64_t stride = bv.byteStride ? std::uint64_t(bv.byteStride) : element;
        if (stride < element)
            throw GltfError{fmt::format("{}: buffer view {} has a stride of {} bytes, less than its elements' {}", label,
                                        a.bufferView, stride, element)};
        const std::uint64_t viewEnd = std::uint64_t(bv.byteOffset) + std::uint64_t(bv.byteLength);
        if (bv.byteOffset > data.size() || bv.byteLength > data.size() || viewEnd > data.size())
            throw GltfError{fmt::format("{}: buffer view {} reaches past the end of buffer {} ({} bytes)", label,
                                        a.bufferView, bv.buffer, data.size())};
        const std::uint64_t start = std::uint64_t(bv.byteOffset) + std::uint64_t(a.byteOffset);
        bool fits = a.byteOffset <= bv.byteLength;
        if (fits && a.count > 0) {
            const std::uint64_t room = viewEnd - start;
            fits = room >= element && std::uint64_t(a.count - 1) <= (room - element) / stride;
        }
        if (!fits)
            throw GltfError{fmt::format("{} ({} elements) reaches past the end of its buffer view {}", label, a.count,
                                        a.bufferView)};
        v.data = data.data() + start;
        v.stride = static_cast<std::size_t>(stride);
        return v;
    }

    MeshMaterial material(int index, TriangleMesh& out) {
        const tinygltf::Material& gm = m_.materials[std::size_t(index)];
        const auto& pbr = gm.pbrMetallicRoughness;
        MeshMaterial mm;
        if (pbr.baseColorFactor.size() >= 3)
            mm.baseColor = glm::dvec3(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2]);
        mm.metallic = pbr.metallicFactor;
        mm.roughness = pbr.roughnessFactor;
        for (double v : {mm.baseColor.r, mm.baseColor.g, mm.baseColor.b, mm.metallic, mm.roughness})
            if (!(v >= 0.0 && v <= 1.0))
                throw GltfError{fmt::format("material {} has a factor outside [0, 1] ({})", index, v)};
        const int tex = pbr.baseColorTexture.index;
        if (tex >= 0) {
            if (tex >= int(m_.textures.size()))
                throw GltfError{fmt::format("material {} refers to texture {}, which does not exist", index, tex)};
            if (pbr.baseColorTexture.texCoord != 0) otherTexCoord_ = true;
            const int image = m_.textures[std::size_t(tex)].source;
            if (image >= int(m_.images.size()))
                throw GltfError{fmt::format("texture {} refers to image {}, which does not exist", tex, image)};
            if (image >= 0) mm.texture = texture(image, out);
        }
        return mm;
    }

    // The image decoded to 8-bit RGBA, once per image.
    int texture(int image, TriangleMesh& out) {
        if (auto it = textureOfImage_.find(image); it != textureOfImage_.end()) return it->second;
        const tinygltf::Image& im = m_.images[std::size_t(image)];
        const int channels = im.component;
        const int bytes = im.bits == 16 ? 2 : im.bits == 8 ? 1 : 0;
        if (im.width <= 0 || im.height <= 0 || channels < 1 || channels > 4 || bytes == 0 ||
            im.image.size() != std::size_t(im.width) * std::size_t(im.height) * std::size_t(channels * bytes))
            throw GltfError{fmt::format("image {} could not be decoded ({}x{}, {} channels of {} bits)", image,
                                        im.width, im.height, channels, im.bits)};
        MeshTexture t;
        t.width = im.width;
        t.height = im.height;
        const std::size_t texels = std::size_t(im.width) * std::size_t(im.height);
        t.rgba.resize(texels * 4);
        for (std::size_t i = 0; i < texels; ++i) {
            auto at = [&](int c) -> std::uint8_t {
                // 16-bit channels keep their high byte (little-endian as stb_image leaves them).
                return im.image[(i * std::size_t(channels) + std::size_t(c)) * std::size_t(bytes) + std::size_t(bytes - 1)];
            };
            std::uint8_t* px = &t.rgba[i * 4];
            if (channels <= 2) {
                px[0] = px[1] = px[2] = at(0);
                px[3] = channels == 2 ? at(1) : 255;
            } else {
                px[0] = at(0);
                px[1] = at(1);
                px[2] = at(2);
                px[3] = channels == 4 ? at(3) : 255;
            }
        }
        const int index = int(out.textures.size());
        out.textures.push_back(std::move(t));
        textureOfImage_[image] = index;
        return index;
    }

    std::uint32_t defaultMaterial(TriangleMesh& out) {
        if (defaultMaterial_ < 0) {
            defaultMaterial_ = int(out.materials.size());
            out.materials.push_back(MeshMaterial{});
        }
        return std::uint32_t(defaultMaterial_);
    }

    void primitive(const Instance& inst, int j, TriangleMesh& out) {
        const tinygltf::Primitive& p = m_.meshes[std::size_t(inst.mesh)].primitives[std::size_t(j)];
        const std::string what = fmt::format("{} primitive {}", meshLabel(inst.mesh), j);
        auto attribute = [&](const char* name) {
            auto it = p.attributes.find(name);
            return it == p.attributes.end() ? -1 : it->second;
        };
        const int posIndex = attribute("POSITION");
        if (posIndex < 0) return;
        const AccessorView pos = accessor(posIndex, what + " POSITION");
        if (pos.components != 3 || pos.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT)
            throw GltfError{fmt::format("{} POSITION is {} of {}, not VEC3 of float", what,
                                        typeName(m_.accessors[std::size_t(posIndex)].type), componentName(pos.componentType))};
        std::optional<AccessorView> nrm, uv;
        if (int i = attribute("NORMAL"); i >= 0) {
            nrm = accessor(i, what + " NORMAL");
            if (nrm->components != 3 || nrm->componentType != TINYGLTF_COMPONENT_TYPE_FLOAT)
                throw GltfError{fmt::format("{} NORMAL is {} of {}, not VEC3 of float", what,
                                            typeName(m_.accessors[std::size_t(i)].type), componentName(nrm->componentType))};
            if (nrm->count != pos.count)
                throw GltfError{fmt::format("{} has {} normals for {} positions", what, nrm->count, pos.count)};
        }
        if (int i = attribute("TEXCOORD_0"); i >= 0) {
            uv = accessor(i, what + " TEXCOORD_0");
            const bool form = uv->componentType == TINYGLTF_COMPONENT_TYPE_FLOAT ||
                              (uv->normalized && (uv->componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                                                  uv->componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT));
            if (uv->components != 2 || !form)
                throw GltfError{fmt::format("{} TEXCOORD_0 is {} of {}{}, not VEC2 of float or of normalized unsigned "
                                            "byte or short",
                                            what, typeName(m_.accessors[std::size_t(i)].type),
                                            uv->normalized ? "normalized " : "", componentName(uv->componentType))};
            if (uv->count != pos.count)
                throw GltfError{fmt::format("{} has {} texture coordinates for {} positions", what, uv->count, pos.count)};
        }
        std::optional<AccessorView> idx;
        std::size_t corners = pos.count;
        if (p.indices >= 0) {
            idx = accessor(p.indices, what + " indices");
            const int ct = idx->componentType;
            if (idx->components != 1 || !(ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                                          ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ||
                                          ct == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
                throw GltfError{fmt::format("{} indices are {} of {}, not SCALAR of unsigned byte, short or int", what,
                                            typeName(m_.accessors[std::size_t(p.indices)].type), componentName(ct))};
            corners = idx->count;
        }
        if (corners % 3 != 0)
            throw GltfError{fmt::format("{} has {} {}, not a multiple of 3", what, corners,
                                        idx ? "indices" : "positions")};

        std::uint32_t materialIndex;
        if (p.material < 0) {
            materialIndex = defaultMaterial(out);
        } else if (p.material >= int(m_.materials.size())) {
            throw GltfError{fmt::format("{} refers to material {}, which does not exist", what, p.material)};
        } else {
            materialIndex = std::uint32_t(p.material);
        }

        // Normals by the inverse transpose (the cofactor matrix, with the sign of the determinant,
        // keeps its direction where the transform is singular); a mirroring transform swaps two
        // corners so that the winding still goes counter-clockwise seen from the normals' side.
        const glm::dmat3 linear(inst.matrix);
        const double det = glm::determinant(linear);
        glm::dmat3 cofactor;
        for (int c = 0; c < 3; ++c) {
            cofactor[c] = glm::cross(linear[(c + 1) % 3], linear[(c + 2) % 3]);
        }
        const glm::dmat3 normalMatrix = det < 0.0 ? -cofactor : cofactor;
        const bool mirrored = det < 0.0;

        for (std::size_t t = 0; t < corners / 3; ++t) {
            MeshTriangle tri;
            tri.material = materialIndex;
            tri.smooth = nrm.has_value();
            for (int k = 0; k < 3; ++k) {
                const int corner = mirrored && k > 0 ? 3 - k : k;
                const std::size_t v = idx ? idx->index(t * 3 + std::size_t(corner)) : t * 3 + std::size_t(corner);
                if (v >= pos.count)
                    throw GltfError{fmt::format("{} index {} is past its {} vertices", what, v, pos.count)};
                const glm::dvec3 local(pos.component(v, 0), pos.component(v, 1), pos.component(v, 2));
                if (!std::isfinite(local.x) || !std::isfinite(local.y) || !std::isfinite(local.z))
                    throw GltfError{fmt::format("{} has a position that is not finite", what)};
                const glm::vec3 world(glm::dvec3(inst.matrix * glm::dvec4(local, 1.0)));
                if (!std::isfinite(world.x) || !std::isfinite(world.y) || !std::isfinite(world.z))
                    throw GltfError{fmt::format("{} is out of range after the transforms", what)};
                tri.position[std::size_t(k)] = world;
                if (nrm) {
                    const glm::dvec3 n(nrm->component(v, 0), nrm->component(v, 1), nrm->component(v, 2));
                    const glm::dvec3 wn = normalMatrix * n;
                    const double len = glm::length(wn);
                    tri.normal[std::size_t(k)] =
                        len > 0.0 && std::isfinite(len) ? glm::vec3(wn / len) : glm::vec3(0.0f);
                }
                if (uv) tri.uv[std::size_t(k)] = glm::vec2(float(uv->component(v, 0)), float(uv->component(v, 1)));
            }
            if (tri.smooth) {
                // A corner without a usable normal takes the face's.
                const glm::vec3 face = glm::cross(tri.position[1] - tri.position[0], tri.position[2] - tri.position[0]);
                const float len = glm::length(face);
                for (auto& n : tri.normal)
                    if (!(glm::length(n) > 0.5f)) n = len > 0.0f && std::isfinite(len) ? face / len : glm::vec3(0.0f);
            }
            out.triangles.push_back(tri);
            if (progress_ && out.triangles.size() % progressStep_ == 0 && out.triangles.size() < progressTotal_)
                (*progress_)(double(out.triangles.size()) / double(progressTotal_));
        }
    }

    const tinygltf::Model& m_;
    glm::dmat4 transform_;
    std::vector<bool> visited_;
    std::map<int, int> textureOfImage_;
    int defaultMaterial_ = -1;
    bool otherTexCoord_ = false;
    const std::function<void(double)>* progress_ = nullptr;
    std::uint64_t progressStep_ = 1, progressTotal_ = 1;
};

}  // namespace

void setGltfProgress(GltfProgress progress) { progressHook() = std::move(progress); }

GltfLoad loadGltf(const std::string& path, const glm::dmat4& transform) {
    GltfLoad result;
    std::vector<unsigned char> bytes;
    if (!readFileBytes(path, bytes, result.error)) return result;

    tinygltf::TinyGLTF loader;
    loader.SetFsCallbacks({&fileExists, &expandFilePath, &readWholeFile, &writeWholeFile, nullptr});
    tinygltf::Model model;
    std::string err, warn;
    const std::string base = fs::path(path).parent_path().string();
    const bool binary = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
    bool ok;
    if (binary) {
        ok = loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()), base);
    } else {
        ok = loader.LoadASCIIFromString(&model, &err, &warn, reinterpret_cast<const char*>(bytes.data()),
                                        static_cast<unsigned int>(bytes.size()), base);
    }
    if (!ok) {
        result.error = fmt::format("'{}' is not a glTF model that can be read: {}", path, oneLine(err));
        return result;
    }
    try {
        Converter converter(model, transform);
        converter.checkRequiredExtensions();
        result.ignored = converter.ignoredFeatures();
        converter.checkPrimitives();
        const std::vector<Instance> instances = converter.instances();
        result.triangles = converter.countTriangles(instances);
        if (result.triangles > kMaxMeshTriangles) {
            result.error = fmt::format("'{}' has {} triangles; at most {} are supported", path, result.triangles,
                                       kMaxMeshTriangles);
            return result;
        }
        converter.checkCountedAccessors(instances);
        std::function<void(double)> progress;
        if (progressHook() && result.triangles >= kGltfProgressTriangles)
            progress = [&](double fraction) { progressHook()(path, fraction); };
        auto mesh = std::make_shared<TriangleMesh>(converter.build(instances, result.triangles, progress));
        if (converter.ignoresOtherTexCoords())
            result.ignored.push_back("texture coordinates other than TEXCOORD_0");
        result.mesh = std::move(mesh);
    } catch (const GltfError& e) {
        result.error = fmt::format("'{}': {}", path, e.message);
    }
    return result;
}

}  // namespace caustica
