// The properties every input of the scene language must keep, whatever its bytes. The libFuzzer
// targets (fuzz_parser.cpp, fuzz_check.cpp) trap when one fails; tests/test_corpus.cpp replays the
// saved corpus through the same checks in the normal build.
//
// Each check returns "" when every property holds, otherwise what failed.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <exception>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include <caustica/dsl/ast.hpp>
#include <caustica/dsl/diagnostics.hpp>
#include <caustica/dsl/format.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/dsl/scene.hpp>
#ifdef CAUSTICA_PROPERTIES_PACK
#include <caustica/pack.hpp>
#endif

namespace caustica::fuzz {

// Characters (UTF-8 lead bytes and single bytes) on each line; columns are counted in characters.
inline std::vector<int> lineLengths(std::string_view text) {
    std::vector<int> lengths(1, 0);
    for (char ch : text) {
        auto c = static_cast<unsigned char>(ch);
        if (c == '\n') lengths.push_back(0);
        else if ((c & 0xC0) != 0x80) ++lengths.back();
    }
    return lengths;
}

// Locations inside the file, the `file:line:col: error: ` shape, file order, the error limit.
inline std::string checkDiagnostics(const std::vector<Diagnostic>& diagnostics, std::string_view text,
                                    const std::string& filename) {
    const std::vector<int> lengths = lineLengths(text);
    const int lines = static_cast<int>(lengths.size());
    int errors = 0;
    std::pair<int, int> previous{0, 0};
    for (const Diagnostic& d : diagnostics) {
        const std::string s = d.str();
        const char* kind = d.isError() ? "error" : "warning";
        if (d.isError()) ++errors;
        if (d.message.empty()) return fmt::format("empty diagnostic message: '{}'", s);
        if (d.message.find('\n') != std::string::npos) return fmt::format("diagnostic message has a newline: '{}'", s);
        if (d.loc.file != filename) return fmt::format("diagnostic names file '{}', not '{}': '{}'", d.loc.file, filename, s);
        std::string prefix;
        if (d.loc.line == 0) {
            if (d.loc.column != 0) return fmt::format("file-level diagnostic has column {}: '{}'", d.loc.column, s);
            prefix = fmt::format("{}: {}: ", filename, kind);
        } else {
            if (d.loc.line < 1 || d.loc.line > lines)
                return fmt::format("diagnostic line {} outside 1..{}: '{}'", d.loc.line, lines, s);
            const int maxColumn = lengths[static_cast<std::size_t>(d.loc.line - 1)] + 1;
            if (d.loc.column < 1 || d.loc.column > maxColumn)
                return fmt::format("diagnostic column {} outside 1..{} of line {}: '{}'", d.loc.column, maxColumn,
                                   d.loc.line, s);
            prefix = fmt::format("{}:{}:{}: {}: ", filename, d.loc.line, d.loc.column, kind);
        }
        if (s.compare(0, prefix.size(), prefix) != 0 || s.size() == prefix.size())
            return fmt::format("diagnostic '{}' does not have the shape '{}message'", s, prefix);
        // File order, file-level diagnostics last.
        std::pair<int, int> key{d.loc.line == 0 ? (1 << 30) : d.loc.line, d.loc.column};
        if (key < previous) return fmt::format("diagnostic '{}' is out of file order", s);
        previous = key;
    }
    if (errors > kMaxReportedErrors + 1)
        return fmt::format("{} errors reported, the limit is {} and one line more", errors, kMaxReportedErrors);
    return {};
}

// ---- scene model comparison (locations ignored) -------------------------------------------------

inline bool same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }
inline bool same(const glm::dvec3& a, const glm::dvec3& b) {
    return same(a.x, b.x) && same(a.y, b.y) && same(a.z, b.z);
}
inline bool same(const Quadric& a, const Quadric& b) {
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (!same(a.m[i][j], b.m[i][j])) return false;
    return true;
}

inline std::string compareShapes(const Shape& a, const Shape& b, const std::string& at) {
    if (a.kind != b.kind) return at + ": shape kind differs";
    if (!same(a.q, b.q)) return at + ": quadric differs";
    if (a.bounded != b.bounded || !same(a.boxMin, b.boxMin) || !same(a.boxMax, b.boxMax)) return at + ": box differs";
    if (a.perturbations.size() != b.perturbations.size()) return at + ": perturbation count differs";
    for (std::size_t i = 0; i < a.perturbations.size(); ++i) {
        const Perturbation &p = a.perturbations[i], &q = b.perturbations[i];
        if (p.kind != q.kind || !same(p.factor, q.factor) || !same(p.q, q.q))
            return fmt::format("{}: perturbation {} differs", at, i);
    }
    return {};
}

inline std::string compareNodes(const Node& a, const Node& b, const std::string& at) {
    if (a.op != b.op) return at + ": tree operation differs";
    if (a.op == NodeOp::Shape) return compareShapes(a.shape, b.shape, at);
    if (a.children.size() != b.children.size()) return at + ": child count differs";
    for (std::size_t i = 0; i < a.children.size(); ++i)
        if (auto e = compareNodes(a.children[i], b.children[i], fmt::format("{}/{}", at, i)); !e.empty()) return e;
    return {};
}

inline std::string compareScenes(const Scene& a, const Scene& b) {
    if (a.name != b.name) return "scene name differs";
    const RenderSettings &ra = a.render, &rb = b.render;
    if (ra.width != rb.width || ra.height != rb.height || ra.slices != rb.slices || !same(ra.filter, rb.filter) ||
        !same(ra.lightScale, rb.lightScale) || !same(ra.maxGain, rb.maxGain))
        return "render settings differ";
    const Camera &ca = a.camera, &cb = b.camera;
    if (!same(ca.eye, cb.eye) || !same(ca.target, cb.target) || !same(ca.up, cb.up) || !same(ca.fov, cb.fov))
        return "camera differs";
    if (a.lights.size() != b.lights.size()) return "light count differs";
    for (std::size_t i = 0; i < a.lights.size(); ++i) {
        const Light &la = a.lights[i], &lb = b.lights[i];
        if (!same(la.direction, lb.direction) || la.frame != lb.frame || !same(la.irradiance, lb.irradiance))
            return fmt::format("light {} differs", i);
    }
    if (!same(a.environment, b.environment)) return "environment differs";
    if (a.bounds.given != b.bounds.given || !same(a.bounds.min, b.bounds.min) || !same(a.bounds.max, b.bounds.max))
        return "bounds differ";
    if (a.materials.size() != b.materials.size()) return "material count differs";
    for (std::size_t i = 0; i < a.materials.size(); ++i) {
        const Material &ma = a.materials[i], &mb = b.materials[i];
        if (ma.name != mb.name || ma.transparent != mb.transparent || !same(ma.ior, mb.ior) ||
            !same(ma.absorption, mb.absorption) || !same(ma.roughness, mb.roughness) || !same(ma.albedo, mb.albedo) ||
            !same(ma.schlick, mb.schlick))
            return fmt::format("material '{}' differs", ma.name);
    }
    if (a.objects.size() != b.objects.size()) return "object count differs";
    for (std::size_t i = 0; i < a.objects.size(); ++i) {
        const Object &oa = a.objects[i], &ob = b.objects[i];
        if (oa.name != ob.name || oa.material != ob.material) return fmt::format("object {} differs", i);
        if (auto e = compareNodes(oa.root, ob.root, "object '" + oa.name + "'"); !e.empty()) return e;
    }
    if (a.meshes.size() != b.meshes.size()) return "mesh count differs";
    for (std::size_t i = 0; i < a.meshes.size(); ++i) {
        const Mesh &ma = a.meshes[i], &mb = b.meshes[i];
        if (ma.name != mb.name || ma.file != mb.file || ma.material != mb.material) return fmt::format("mesh {} differs", i);
        for (int c = 0; c < 4; ++c)
            for (int r = 0; r < 4; ++r)
                if (!same(ma.transform[c][r], mb.transform[c][r])) return fmt::format("mesh '{}': transform differs", ma.name);
        if (!ma.model || !mb.model || ma.model->triangles.size() != mb.model->triangles.size() ||
            !same(ma.model->boxMin, mb.model->boxMin) || !same(ma.model->boxMax, mb.model->boxMax))
            return fmt::format("mesh '{}': model differs", ma.name);
    }
    return {};
}

// ---- the validated model promises finite numbers ------------------------------------------------

inline bool finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
inline bool finite(const Quadric& q) {
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (!std::isfinite(q.m[i][j])) return false;
    return true;
}
inline std::string checkNodeFinite(const Node& n) {
    if (n.op != NodeOp::Shape) {
        if (n.children.empty()) return "tree node without children";
        for (auto& c : n.children)
            if (auto e = checkNodeFinite(c); !e.empty()) return e;
        return {};
    }
    if (!finite(n.shape.q)) return "shape quadric not finite";
    if (!finite(n.shape.boxMin) || !finite(n.shape.boxMax)) return "shape box not finite";
    for (auto& p : n.shape.perturbations)
        if (!std::isfinite(p.factor) || !finite(p.q)) return "perturbation not finite";
    return {};
}
inline std::string checkSceneValid(const Scene& s) {
    const Camera& c = s.camera;
    if (!finite(c.eye) || !finite(c.target) || !finite(c.up) || !std::isfinite(c.fov)) return "camera not finite";
    if (s.lights.empty()) return "valid scene without a light";
    for (auto& l : s.lights) {
        if (!finite(l.direction) || !finite(l.irradiance)) return "light not finite";
        if (std::abs(glm::length(l.direction) - 1.0) > 1e-9) return "light direction not unit length";
    }
    if (!finite(s.environment) || !finite(s.bounds.min) || !finite(s.bounds.max)) return "environment/bounds not finite";
    for (auto& m : s.materials)
        if (!std::isfinite(m.ior) || !finite(m.absorption) || !std::isfinite(m.roughness) || !finite(m.albedo) ||
            !std::isfinite(m.schlick))
            return fmt::format("material '{}' not finite", m.name);
    for (auto& o : s.objects) {
        if (o.material < 0 || o.material >= static_cast<int>(s.materials.size()))
            return fmt::format("object '{}' has material index {}", o.name, o.material);
        if (auto e = checkNodeFinite(o.root); !e.empty()) return fmt::format("object '{}': {}", o.name, e);
    }
    for (auto& m : s.meshes) {
        if (m.material < -1 || m.material >= static_cast<int>(s.materials.size()) ||
            (m.material >= 0 && s.materials[static_cast<std::size_t>(m.material)].transparent))
            return fmt::format("mesh '{}' has material index {}", m.name, m.material);
        if (!m.model || m.model->triangles.empty() || m.model->materials.empty()) return fmt::format("mesh '{}' has no model", m.name);
        if (!finite(m.model->boxMin) || !finite(m.model->boxMax)) return fmt::format("mesh '{}': box not finite", m.name);
        for (auto& t : m.model->triangles) {
            if (t.material >= m.model->materials.size()) return fmt::format("mesh '{}': triangle material out of range", m.name);
            for (auto& p : t.position)
                for (int i = 0; i < 3; ++i)
                    if (!(p[i] >= m.model->boxMin[i] && p[i] <= m.model->boxMax[i]))
                        return fmt::format("mesh '{}': a corner outside its box", m.name);
        }
    }
    return {};
}

// ---- stage by stage -----------------------------------------------------------------------------

inline std::string describe(const std::exception& e) { return fmt::format("threw '{}'", e.what()); }

// parseSceneText, then for a valid scene: formatSceneText, re-parse, same scene, format idempotent.
// For any syntactically well-formed input: formatSyntax re-parses without syntax errors and is
// idempotent.
inline std::string checkParse(std::string_view text, const std::string& filename) {
    LoadResult r;
    try {
        r = parseSceneText(text, filename);
    } catch (const std::exception& e) {
        return "parseSceneText " + describe(e);
    } catch (...) {
        return "parseSceneText threw a non-standard exception";
    }
    if (auto e = checkDiagnostics(r.diagnostics, text, filename); !e.empty()) return e;
    if (r.ok() == hasErrors(r.diagnostics)) return "scene presence disagrees with the error diagnostics";

    try {
        SyntaxTree tree = parseSyntax(text, filename);
        if (tree.ok()) {
            std::string once = formatSyntax(tree);
            SyntaxTree again = parseSyntax(once, filename);
            if (!again.ok()) return "formatSyntax output has syntax errors: " + again.diagnostics.front().str();
            if (formatSyntax(again) != once)
                return "formatSyntax is not idempotent:\n--- once ---\n" + once + "--- twice ---\n" + formatSyntax(again);
        }
    } catch (const std::exception& e) {
        return "parseSyntax/formatSyntax " + describe(e);
    }

    if (!r.ok()) {
        try {
            (void)formatSceneText(text, filename);
            return "formatSceneText accepted an invalid scene";
        } catch (const SceneError& e) {
            if (std::string_view(e.what()).empty()) return "SceneError with an empty message";
        } catch (const std::exception& e) {
            return "formatSceneText on an invalid scene " + describe(e);
        }
        return {};
    }

    if (auto e = checkSceneValid(*r.scene); !e.empty()) return "validated scene: " + e;
    std::string formatted;
    try {
        formatted = formatSceneText(text, filename);
    } catch (const std::exception& e) {
        return "formatSceneText on a valid scene " + describe(e);
    }
    LoadResult again;
    try {
        again = parseSceneText(formatted, filename);
    } catch (const std::exception& e) {
        return "re-parse of the formatted scene " + describe(e);
    }
    if (!again.ok()) {
        std::string first;
        for (auto& d : again.diagnostics)
            if (d.isError()) { first = d.str(); break; }
        return "formatted scene does not parse: " + first + "\n--- formatted ---\n" + formatted;
    }
    if (auto e = compareScenes(*r.scene, *again.scene); !e.empty())
        return "formatted scene differs: " + e + "\n--- formatted ---\n" + formatted;
    auto warnings = [](const std::vector<Diagnostic>& ds) {
        std::vector<std::string> w;
        for (auto& d : ds)
            if (!d.isError()) w.push_back(d.message);
        std::sort(w.begin(), w.end());
        return w;
    };
    if (warnings(r.diagnostics) != warnings(again.diagnostics)) return "formatted scene has different warnings";
    try {
        if (formatSceneText(formatted, filename) != formatted) return "formatSceneText is not idempotent";
    } catch (const std::exception& e) {
        return "formatSceneText of its own output " + describe(e);
    }
    return {};
}

#ifdef CAUSTICA_PROPERTIES_PACK
inline bool finite(const glm::vec4& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) && std::isfinite(v.w);
}
inline bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
inline bool finite(float v) { return std::isfinite(v); }
inline bool finite(const glm::mat4& m) { return finite(m[0]) && finite(m[1]) && finite(m[2]) && finite(m[3]); }

// What the packed buffers hand the GPU is finite in float (the validated model keeps every
// number within single precision).
inline std::string checkPackedFinite(const PackedScene& p, const gpu::FrameParams& f) {
    for (auto& s : p.shapes)
        if (!finite(s.q)) return "packed shape quadric not finite in float";
    for (auto& s : p.perturbations)
        if (!finite(s.q) || !finite(s.factor)) return "packed perturbation not finite in float";
    for (auto& o : p.objects)
        if (!finite(o.boxMin) || !finite(o.boxMax)) return "packed object box not finite in float";
    for (auto& m : p.materials)
        if (!finite(m.absorption) || !finite(m.ior) || !finite(m.albedo) || !finite(m.schlick) || !finite(m.roughness))
            return "packed material not finite in float";
    // Every member before the image size is a float (camera, planes, light texel, shading, bounds).
    const auto* words = reinterpret_cast<const float*>(&f);
    for (std::size_t i = 0; i < offsetof(gpu::FrameParams, width) / sizeof(float); ++i)
        if (!std::isfinite(words[i])) return "frame parameters not finite in float";
    for (std::uint32_t i = 0; i < f.lightCount; ++i)
        if (!finite(f.lights[i].direction) || !finite(f.lights[i].deposits) || !finite(f.lights[i].irradiance)) return "packed light not finite in float";
    return {};
}

// End to end, as `caustica check` does: load the file, and for a valid scene pack it for the GPU
// and make the frame parameters. packScene may only throw std::invalid_argument.
inline std::string checkFile(const std::string& path, std::string_view text, bool strictFloat = true) {
    LoadResult r;
    try {
        r = loadSceneFile(path);
    } catch (const std::exception& e) {
        return "loadSceneFile " + describe(e);
    } catch (...) {
        return "loadSceneFile threw a non-standard exception";
    }
    if (auto e = checkDiagnostics(r.diagnostics, text, path); !e.empty()) return e;
    if (!r.ok()) return {};
    if (auto e = checkSceneValid(*r.scene); !e.empty()) return "validated scene: " + e;
    PackedScene packed;
    try {
        packed = packScene(*r.scene);
    } catch (const std::invalid_argument&) {
        return {};  // documented: a tree deeper than the shader's stack
    } catch (const std::exception& e) {
        return "packScene " + describe(e);
    } catch (...) {
        return "packScene threw a non-standard exception";
    }
    if (packed.objects.size() != r.scene->objects.size() + r.scene->meshes.size()) return "packScene lost objects";
    gpu::FrameParams frame{};
    try {
        frame = makeFrameParams(*r.scene);
    } catch (const std::exception& e) {
        return "makeFrameParams " + describe(e);
    }
    if (frame.width == 0 || frame.height == 0 || frame.lightWidth == 0 || frame.lightHeight == 0)
        return "frame parameters with an empty image or light grid";
    if (strictFloat) return checkPackedFinite(packed, frame);
    return {};
}
#endif

}  // namespace caustica::fuzz
