// Stage 3: syntax tree -> validated scene model.
#include <algorithm>
#include <cmath>
#include <set>
#include <filesystem>
#include <map>
#include <optional>

#include <fmt/format.h>

#include "caustica/dsl/format.hpp"
#include "caustica/dsl/gltf.hpp"
#include "caustica/dsl/lexer.hpp"
#include "caustica/dsl/overrides.hpp"
#include "caustica/dsl/parser.hpp"
#include "caustica/dsl/quadrics.hpp"
#include "validate_util.hpp"

namespace caustica {

namespace {

using detail::ParamSpec;

const std::vector<std::string> kTopKeywords = {"render", "camera", "light", "environment", "bounds", "material", "object", "mesh"};
const std::vector<std::string> kShapeKeywords = {"sphere", "ellipsoid", "cylinder", "cone", "paraboloid", "plane", "quadric"};
const std::vector<std::string> kTreeKeywords = {"union", "intersect", "subtract"};
const std::vector<std::string> kTransformKeywords = {"translate", "rotate", "scale"};
const std::vector<std::string> kMaterialKeyword = {"material"};

bool contains(const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
}

std::vector<std::string> concat(std::initializer_list<const std::vector<std::string>*> lists) {
    std::vector<std::string> out;
    for (auto* l : lists) out.insert(out.end(), l->begin(), l->end());
    return out;
}

std::string where(const FileLoc& loc) { return fmt::format("{}:{}", loc.line, loc.column); }

// The parameters of one block, checked against a table.
class Params {
public:
    Params(const SyntaxItem& owner, std::vector<ParamSpec> specs, DiagnosticSink& sink)
        : owner_(owner), specs_(std::move(specs)), sink_(sink) {}

    // Records `item` if it is one of the table's parameters; returns false when it is not.
    bool take(const SyntaxItem& item) {
        const ParamSpec* spec = find(item.keyword);
        if (!spec) return false;
        auto [it, fresh] = seen_.emplace(item.keyword, &item);
        if (!fresh) {
            sink_.error(item.loc, fmt::format("duplicate parameter '{}' (first given at {})", item.keyword,
                                              where(it->second->loc)));
            return true;
        }
        if (item.hasBlock || !item.nested.empty()) {
            sink_.error(item.hasBlock ? item.blockLoc : item.nested.front().loc,
                        fmt::format("'{}' does not take a block", item.keyword));
        }
        if (spec->isName) {
            bool good = item.args.size() == 1 && item.args[0].isWord;
            if (!good) {
                sink_.error(item.loc, fmt::format("'{}' takes one name", item.keyword));
                bad_.insert(item.keyword);
            }
            return true;
        }
        if (spec->isString) {
            bool good = item.args.size() == 1 && item.args[0].isString;
            if (!good) {
                sink_.error(item.loc, fmt::format("'{}' takes one string in double quotes, e.g. {} \"models/table.glb\"",
                                                  item.keyword, item.keyword));
                bad_.insert(item.keyword);
            }
            return true;
        }
        int n = static_cast<int>(item.args.size());
        for (auto& a : item.args) {
            if (a.isString) {
                sink_.error(a.loc, fmt::format("'{}' takes numbers, got the string \"{}\"", item.keyword, a.text));
                bad_.insert(item.keyword);
                return true;
            }
            if (a.isWord) {
                sink_.error(a.loc, spellsNonFinite(a.text)
                                       ? fmt::format("'{}' takes finite numbers only, got {}", item.keyword, a.text)
                                       : fmt::format("'{}' takes numbers, got the name '{}'", item.keyword, a.text));
                bad_.insert(item.keyword);
                return true;
            }
            if (std::abs(a.number) > kMaxMagnitude) {
                sink_.error(a.loc, fmt::format("'{}' is too large (magnitude at most 1e30), got {}", item.keyword, a.text));
                bad_.insert(item.keyword);
                return true;
            }
        }
        if (n != spec->count && n != spec->altCount) {
            std::string takes = spec->altCount >= 0 ? fmt::format("{} or {}", spec->count, spec->altCount)
                                                    : fmt::format("{}", spec->count);
            sink_.error(item.loc, fmt::format("'{}' takes {} number{}, got {}", item.keyword, takes,
                                              (spec->count == 1 && spec->altCount < 0) ? "" : "s", n));
            bad_.insert(item.keyword);
        }
        return true;
    }

    // Reports the required parameters that were not given.
    void requireAll(const std::string& what) {
        for (auto& s : specs_) {
            if (s.required && !seen_.count(s.name))
                sink_.error(owner_.loc, fmt::format("{} is missing '{}'", what, s.name));
        }
    }

    bool given(const std::string& name) const { return seen_.count(name) > 0; }
    const SyntaxItem* item(const std::string& name) const {
        auto it = seen_.find(name);
        return it == seen_.end() ? nullptr : it->second;
    }
    // The item when it was given with the right form.
    const SyntaxItem* good(const std::string& name) const {
        if (bad_.count(name)) return nullptr;
        return item(name);
    }

    std::vector<std::string> names() const {
        std::vector<std::string> n;
        for (auto& s : specs_) n.push_back(s.name);
        return n;
    }

private:
    const ParamSpec* find(const std::string& name) const {
        for (auto& s : specs_)
            if (name == s.name) return &s;
        return nullptr;
    }

    const SyntaxItem& owner_;
    std::vector<ParamSpec> specs_;
    DiagnosticSink& sink_;
    std::map<std::string, const SyntaxItem*> seen_;
    std::set<std::string> bad_;
};

class Builder {
public:
    Builder(const SyntaxTree& tree, DiagnosticSink& sink) : tree_(tree), sink_(sink) {}

    std::optional<Scene> run() {
        scene_.name = std::filesystem::path(tree_.filename).stem().string();
        // Materials first, so that objects may name materials defined after them.
        for (auto& item : tree_.items)
            if (item.keyword == "material") material(item);
        for (auto& item : tree_.items) {
            const std::string& k = item.keyword;
            if (k == "material") continue;
            if (k == "render") once(item, renderSeen_) && (render(item), true);
            else if (k == "camera") once(item, cameraSeen_) && (camera(item), true);
            else if (k == "light") light(item);
            else if (k == "environment") once(item, environmentSeen_) && (environment(item), true);
            else if (k == "bounds") once(item, boundsSeen_) && (bounds(item), true);
            else if (k == "object") object(item);
            else if (k == "mesh") mesh(item);
            else unknown(item, kTopKeywords, "at the top level");
        }
        checkLights();
        if (!sink_.hasErrors()) warnOutsideBounds();
        for (std::size_t i = 0; i < scene_.materials.size(); ++i) {
            if (!materialUsed_[i])
                sink_.warning(scene_.materials[i].loc,
                              fmt::format("material '{}' is not used", scene_.materials[i].name));
        }
        if (sink_.hasErrors()) return std::nullopt;
        return scene_;
    }

private:
    // ---- objects the bounds leave out ------------------------------------------------------------

    // Where a tree's inside can be: a box when its shapes bound it, and whether it misses the
    // scene's bounds altogether (the sweep then never meets it).
    struct Reach {
        bool bounded = false;
        glm::dvec3 min{0.0}, max{0.0};
        bool outside = false;
    };

    bool missesBounds(const glm::dvec3& lo, const glm::dvec3& hi) const {
        const Bounds& b = scene_.bounds;
        for (int i = 0; i < 3; ++i)
            if (lo[i] > hi[i]) return false;  // empty for reasons of its own, not the bounds'
        for (int i = 0; i < 3; ++i)
            if (hi[i] < b.min[i] || lo[i] > b.max[i]) return true;
        return false;
    }

    // A half-space (a plane: F linear) whose inside holds no corner of the bounds misses them.
    bool halfSpaceMissesBounds(const Shape& shape) const {
        if (!shape.perturbations.empty()) return false;
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r)
                if (shape.q.m[c][r] != 0.0) return false;
        const Bounds& b = scene_.bounds;
        for (int i = 0; i < 8; ++i) {
            const glm::dvec4 x((i & 1) ? b.max.x : b.min.x, (i & 2) ? b.max.y : b.min.y,
                               (i & 4) ? b.max.z : b.min.z, 1.0);
            if (glm::dot(x, shape.q.m * x) >= 0.0) return false;
        }
        return true;
    }

    Reach reach(const Node& n) const {
        Reach r;
        if (n.op == NodeOp::Shape) {
            r.bounded = n.shape.bounded;
            r.min = n.shape.boxMin;
            r.max = n.shape.boxMax;
            r.outside = r.bounded ? missesBounds(r.min, r.max) : halfSpaceMissesBounds(n.shape);
            return r;
        }
        if (n.children.empty()) return r;
        r = reach(n.children[0]);
        if (n.op == NodeOp::Subtract) return r;  // what is cut away only takes from the first part
        for (std::size_t i = 1; i < n.children.size(); ++i) {
            const Reach c = reach(n.children[i]);
            if (n.op == NodeOp::Union) {
                r.outside = r.outside && c.outside;
                if (r.bounded && c.bounded) r.min = glm::min(r.min, c.min), r.max = glm::max(r.max, c.max);
                r.bounded = r.bounded && c.bounded;
            } else {  // intersect
                r.outside = r.outside || c.outside;
                if (r.bounded && c.bounded) r.min = glm::max(r.min, c.min), r.max = glm::min(r.max, c.max);
                else if (c.bounded) r.min = c.min, r.max = c.max;
                r.bounded = r.bounded || c.bounded;
            }
        }
        if (n.op == NodeOp::Intersect && r.bounded && missesBounds(r.min, r.max)) r.outside = true;
        return r;
    }

    // A warning, not an error: the scene still renders, only without the object.
    void warnOutsideBounds() {
        const Bounds& b = scene_.bounds;
        const std::string bounds =
            fmt::format("{}min {:g} {:g} {:g} max {:g} {:g} {:g}", b.given ? "" : "not given, so ", b.min.x, b.min.y,
                        b.min.z, b.max.x, b.max.y, b.max.z);
        for (const Object& o : scene_.objects) {
            if (!reach(o.root).outside) continue;
            sink_.warning(o.loc, fmt::format("object '{}' lies entirely outside the scene's bounds ({}): it is not "
                                             "drawn",
                                             o.name, bounds));
        }
        for (const Mesh& m : scene_.meshes) {
            if (!m.model || !missesBounds(m.model->boxMin, m.model->boxMax)) continue;
            sink_.warning(m.loc, fmt::format("mesh '{}' lies entirely outside the scene's bounds ({}): it is not drawn",
                                             m.name, bounds));
        }
    }

    // ---- helpers -------------------------------------------------------------------------------

    void unknown(const SyntaxItem& item, const std::vector<std::string>& known, const std::string& context) {
        if (item.keyword.empty()) return;  // reported by the parser
        sink_.error(item.loc, fmt::format("unknown keyword '{}' {}{}", item.keyword, context,
                                          didYouMean(item.keyword, known)));
    }

    bool once(const SyntaxItem& item, const SyntaxItem*& first) {
        if (first) {
            sink_.error(item.loc, fmt::format("duplicate '{}' statement (first at {})", item.keyword, where(first->loc)));
            return false;
        }
        first = &item;
        return true;
    }

    // Checks `keyword [name] { ... }` and returns the name ("" when there is none or it is not wanted).
    std::string statementForm(const SyntaxItem& item, bool wantsName) {
        std::string name;
        std::size_t i = 0;
        if (wantsName) {
            if (!item.args.empty() && item.args[0].isWord) {
                name = item.args[0].text;
                i = 1;
            } else {
                sink_.error(item.loc, fmt::format("'{}' needs a name", item.keyword));
            }
        }
        if (i < item.args.size()) {
            const SyntaxValue& a = item.args[i];
            if (a.isString)
                sink_.error(a.loc, fmt::format("unexpected string \"{}\" after '{}'", a.text, item.keyword));
            else
                sink_.error(a.loc, fmt::format("unexpected {} '{}' after '{}'", a.isWord ? "name" : "number", a.text,
                                               item.keyword));
        }
        if (!item.nested.empty()) sink_.error(item.nested.front().loc, "unexpected shape here");
        if (!item.hasBlock) sink_.error(item.loc, fmt::format("'{}' needs a block '{{ ... }}'", item.keyword));
        return name;
    }

    static double num(const SyntaxItem& item, std::size_t i = 0) { return item.args[i].number; }
    static glm::dvec3 vec(const SyntaxItem& item, std::size_t first = 0) {
        return {item.args[first].number, item.args[first + 1].number, item.args[first + 2].number};
    }

    // Value checks: report at the number's own location.
    bool positive(const SyntaxItem* it, std::size_t i = 0) {
        if (it->args[i].number > 0.0) return true;
        sink_.error(it->args[i].loc, fmt::format("'{}' must be positive, got {}", it->keyword, it->args[i].text));
        return false;
    }
    bool nonNegative(const SyntaxItem* it) {
        bool ok = true;
        for (auto& a : it->args)
            if (!(a.number >= 0.0)) {
                sink_.error(a.loc, fmt::format("'{}' must not be negative, got {}", it->keyword, a.text));
                ok = false;
            }
        return ok;
    }
    bool inRange(const SyntaxItem* it, double lo, bool loOpen, double hi, bool hiOpen, const char* unit = "") {
        bool ok = true;
        for (auto& a : it->args) {
            double v = a.number;
            bool good = (loOpen ? v > lo : v >= lo) && (hiOpen ? v < hi : v <= hi);
            if (!good) {
                sink_.error(a.loc, fmt::format("'{}' must be in {}{}, {}{}{}, got {}", it->keyword, loOpen ? '(' : '[',
                                               formatNumber(lo), formatNumber(hi), hiOpen ? ')' : ']', unit, a.text));
                ok = false;
            }
        }
        return ok;
    }
    std::optional<glm::dvec3> direction(const SyntaxItem* it) {
        glm::dvec3 v = vec(*it);
        // Scale by the largest component first so that huge components do not overflow the length.
        double largest = std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)});
        if (!(largest > 0.0)) {
            sink_.error(it->loc, fmt::format("'{}' must not be zero-length", it->keyword));
            return std::nullopt;
        }
        return glm::normalize(v / largest);
    }

    // ---- top-level statements ------------------------------------------------------------------

    void render(const SyntaxItem& item) {
        statementForm(item, false);
        Params p(item, detail::renderSpecs(), sink_);
        for (auto& c : item.children)
            if (!p.take(c)) unknown(c, p.names(), "in 'render'");
        auto& r = scene_.render;
        if (auto* it = p.good("quality")) {
            std::string problem = detail::applyQualityName(r, it->args[0].text);
            if (!problem.empty()) sink_.error(it->args[0].loc, problem);
        }
        for (auto& key : overrideKeys()) {
            if (key == "quality") continue;
            if (auto* it = p.good(key)) {
                std::string problem = detail::applyRenderValue(r, key, it->args[0].number, it->args[0].text);
                if (!problem.empty()) sink_.error(it->args[0].loc, problem);
            }
        }
        for (const char* key : {"error", "budget"})
            if (!r.autoQuality && p.given(key))
                sink_.warning(p.item(key)->loc, fmt::format("'{}' has no effect without 'quality auto'", key));
    }

    void camera(const SyntaxItem& item) {
        statementForm(item, false);
        Params p(item, detail::blockSpecs("camera"), sink_);
        for (auto& c : item.children)
            if (!p.take(c)) unknown(c, p.names(), "in 'camera'");
        p.requireAll("'camera'");
        auto& cam = scene_.camera;
        cam.loc = item.loc;
        bool ok = p.good("eye") && p.good("target");
        if (auto* it = p.good("eye")) cam.eye = vec(*it);
        if (auto* it = p.good("target")) cam.target = vec(*it);
        if (auto* it = p.good("fov")) {
            if (inRange(it, 0.0, true, 180.0, true, " degrees")) cam.fov = num(*it);
        }
        if (auto* it = p.good("up")) {
            if (auto u = direction(it)) cam.up = *u;
            else ok = false;
        } else if (p.given("up")) {
            ok = false;
        }
        if (!ok) return;
        glm::dvec3 view = cam.target - cam.eye;
        if (!(glm::length(view) > 0.0)) {
            sink_.error(p.item("target")->loc, "camera 'eye' and 'target' are the same point");
            return;
        }
        glm::dvec3 f = glm::normalize(view);
        glm::dvec3 c = glm::cross(f, glm::normalize(cam.up));
        if (!(glm::length(c) > 1e-9)) {
            sink_.error(p.given("up") ? p.item("up")->loc : item.loc, "camera 'up' is parallel to the view direction");
            return;
        }
        cameraValid_ = true;
    }

    void light(const SyntaxItem& item) {
        statementForm(item, false);
        Params p(item, detail::blockSpecs("light"), sink_);
        for (auto& c : item.children)
            if (!p.take(c)) unknown(c, p.names(), "in 'light'");
        p.requireAll("'light'");
        if (static_cast<int>(scene_.lights.size()) == kMaxLights) {
            sink_.error(item.loc, fmt::format("too many lights: at most {} are supported", kMaxLights));
            ++extraLights_;
            return;
        }
        Light l;
        l.loc = item.loc;
        bool ok = true;
        if (auto* it = p.good("direction")) {
            if (auto d = direction(it)) l.direction = *d;
            else ok = false;
        } else {
            ok = false;
        }
        if (auto* it = p.good("irradiance")) {
            if (nonNegative(it)) l.irradiance = vec(*it);
        }
        if (auto* it = p.good("frame")) {
            const std::string& f = it->args[0].text;
            if (f == "camera") l.frame = LightFrame::Camera;
            else if (f == "world") l.frame = LightFrame::World;
            else
                sink_.error(it->args[0].loc, fmt::format("'frame' must be 'camera' or 'world', got '{}'{}", f,
                                                         didYouMean(f, {"camera", "world"})));
        }
        scene_.lights.push_back(l);
        lightDirectionOk_.push_back(ok);
        lightDirectionLoc_.push_back(p.item("direction") ? p.item("direction")->loc : item.loc);
    }

    void checkLights() {
        if (scene_.lights.empty() && extraLights_ == 0) {
            sink_.error({tree_.filename, 0, 0}, "scene has no light");
            return;
        }
        if (!cameraValid_ && cameraSeen_) return;  // the camera's own error says enough
        const Camera& cam = scene_.camera;
        glm::dvec3 forward = glm::normalize(cam.target - cam.eye);
        glm::dvec3 right = glm::normalize(glm::cross(forward, cam.up));
        glm::dvec3 up = glm::cross(right, forward);
        for (std::size_t i = 0; i < scene_.lights.size(); ++i) {
            if (!lightDirectionOk_[i]) continue;
            const Light& l = scene_.lights[i];
            glm::dvec3 d = l.direction;
            if (l.frame == LightFrame::Camera) d = d.x * right + d.y * up + d.z * forward;
            double c = glm::dot(d, forward);
            if (std::abs(c) <= 1e-12) {
                sink_.error(lightDirectionLoc_[i],
                            "light travels across the view direction (dot(direction, forward) = 0); the plane "
                            "sweep needs light from the viewer's hemisphere");
            } else if (c < 0.0) {
                sink_.error(lightDirectionLoc_[i],
                            fmt::format("light travels towards the camera (dot(direction, forward) = {:.3g}); the "
                                        "plane sweep needs light from the viewer's hemisphere",
                                        c));
            }
        }
    }

    void environment(const SyntaxItem& item) {
        statementForm(item, false);
        Params p(item, detail::blockSpecs("environment"), sink_);
        for (auto& c : item.children)
            if (!p.take(c)) unknown(c, p.names(), "in 'environment'");
        p.requireAll("'environment'");
        if (auto* it = p.good("radiance"))
            if (nonNegative(it)) scene_.environment = vec(*it);
    }

    void bounds(const SyntaxItem& item) {
        statementForm(item, false);
        Params p(item, detail::blockSpecs("bounds"), sink_);
        for (auto& c : item.children)
            if (!p.take(c)) unknown(c, p.names(), "in 'bounds'");
        p.requireAll("'bounds'");
        auto* lo = p.good("min");
        auto* hi = p.good("max");
        if (!lo || !hi) return;
        for (int i = 0; i < 3; ++i) {
            if (!(lo->args[i].number < hi->args[i].number)) {
                sink_.error(hi->loc, fmt::format("bounds 'min' must be less than 'max' on every axis ({}: {} >= {})",
                                                 "xyz"[i], lo->args[i].text, hi->args[i].text));
                return;
            }
        }
        scene_.bounds.min = vec(*lo);
        scene_.bounds.max = vec(*hi);
        scene_.bounds.given = true;
    }

    void material(const SyntaxItem& item) {
        std::string name = statementForm(item, true);
        Params p(item, detail::blockSpecs("material"), sink_);
        const SyntaxItem* transferItem = nullptr;
        for (auto& c : item.children) {
            if (c.keyword == "transfer") {
                if (transferItem)
                    sink_.error(c.loc, fmt::format("duplicate 'transfer' (first given at {})", where(transferItem->loc)));
                else
                    transferItem = &c;
                continue;
            }
            if (!p.take(c)) {
                std::vector<std::string> known = p.names();
                known.push_back("transfer");
                unknown(c, known, "in 'material'");
            }
        }
        Material m;
        m.name = name;
        m.loc = item.loc;
        // A medium without 'ior' (smoke, glowing gas) is transparent with index 1; a material
        // that names a receiver's keys and no 'ior' is an opaque receiver, which has no medium.
        const bool receiver = !p.given("ior") && (p.given("albedo") || p.given("schlick") || p.given("coat") ||
                                                  p.given("subsurface") || p.given("metal"));
        m.transparent = p.given("ior") || (!receiver && (p.given("scattering") || p.given("emission")));
        if (auto* it = p.good("ior"))
            if (positive(it)) m.ior = num(*it);
        if (auto* it = p.good("roughness"))
            if (inRange(it, 0.0, true, 1.0, false)) m.roughness = num(*it);
        if (m.transparent) {
            const char* why = p.given("ior") ? "(one with 'ior')" : "(a medium: one with 'scattering' or 'emission')";
            for (const char* k : {"albedo", "schlick", "coat", "subsurface", "metal"})
                if (auto* it = p.item(k))
                    sink_.error(it->loc, fmt::format("parameter '{}' is not used by a transparent material {}", k, why));
            if (auto* it = p.good("absorption"))
                if (nonNegative(it)) m.absorption = vec(*it);
            if (auto* it = p.good("scattering"))
                if (nonNegative(it)) m.scattering = vec(*it);
            if (auto* it = p.good("emission"))
                if (nonNegative(it)) m.emission = vec(*it);
            if (auto* it = p.good("phase"))
                if (inRange(it, -1.0, true, 1.0, true)) m.phase = num(*it);
            if (transferItem) m.transfer = transfer(*transferItem);
        } else {
            for (const char* k : {"scattering", "phase", "emission"})
                if (auto* it = p.item(k))
                    sink_.error(it->loc, fmt::format("parameter '{}' is not used by an opaque receiver (one with "
                                                     "'albedo', 'schlick' or 'coat' and no 'ior'): a medium is "
                                                     "transparent",
                                                     k));
            if (transferItem)
                sink_.error(transferItem->loc, "'transfer' is not used by an opaque material (one without 'ior'): "
                                               "only a transparent object has an inside for it");
            if (auto* it = p.item("absorption"))
                sink_.error(it->loc, "parameter 'absorption' is not used by an opaque material (one without 'ior')");
            if (auto* it = p.good("albedo"))
                if (inRange(it, 0.0, false, 1.0, false)) m.albedo = vec(*it);
            if (auto* it = p.good("schlick"))
                if (inRange(it, 0.0, false, 1.0, false)) m.schlick = num(*it);
            if (auto* it = p.good("coat")) {
                if (inRange(it, 1.0, true, 3.0, false)) m.coat = num(*it);
                if (auto* s = p.item("schlick"))
                    sink_.error(s->loc, "parameter 'schlick' is not used by a coated material (one with 'coat': "
                                        "its highlight is the coat's, of 'roughness')");
            }
            if (auto* it = p.good("subsurface")) {
                const double v = num(*it);
                if (v != 0.0 && v != 1.0)
                    sink_.error(it->args[0].loc, fmt::format("'subsurface' must be 0 or 1, got {}", it->args[0].text));
                else if (v == 1.0 && !p.given("coat"))
                    sink_.error(it->loc, "'subsurface 1' needs a coat over the medium: add 'coat N' (1 < N <= 3, "
                                         "e.g. coat 1.4 for wax)");
                else
                    m.subsurface = v == 1.0;
            }
            if (auto* it = p.good("metal")) {
                // A mirror: its reflectance at normal incidence, Schlick's F0 per channel.
                if (inRange(it, 0.0, false, 1.0, false)) {
                    m.metal = vec(*it);
                    if (m.metal == glm::dvec3(0.0))
                        sink_.error(it->loc, "'metal' reflects nothing at 0 0 0: give its reflectance at normal "
                                             "incidence, e.g. metal 0.95 0.64 0.54 for copper");
                }
                for (const char* k : {"albedo", "schlick", "coat", "subsurface", "roughness"})
                    if (auto* other = p.item(k))
                        sink_.error(other->loc, fmt::format("parameter '{}' is not used by a metal (one with 'metal': "
                                                            "an ideal mirror)", k));
            }
        }
        if (name.empty()) return;
        if (auto found = materialIndex_.find(name); found != materialIndex_.end()) {
            sink_.error(item.args[0].loc, fmt::format("duplicate material '{}' (first defined at {})", name,
                                                      where(scene_.materials[found->second].loc)));
            return;
        }
        materialIndex_[name] = static_cast<int>(scene_.materials.size());
        scene_.materials.push_back(m);
        materialUsed_.push_back(false);
    }

    // `transfer { at V key values ... }`: per key the points that name it, in the order written,
    // which must be that of increasing `at`.
    TransferFunction transfer(const SyntaxItem& item) {
        TransferFunction t;
        t.loc = item.loc;
        statementForm(item, false);
        if (!item.hasBlock) {
            sink_.error(item.loc, "'transfer' takes a block: transfer { at 0 ior 1.5  at 0.3 ior 1.6 }");
            return t;
        }
        static const std::vector<std::string> known = {"at", "ior", "absorption", "scattering", "emission"};
        const SyntaxItem* at = nullptr;  // the point being filled
        double atValue = 0.0;
        bool atGood = false, atGaveValues = true;
        std::set<std::string> atKeys;
        auto closePoint = [&] {
            if (at && !atGaveValues)
                sink_.error(at->loc, fmt::format("'at {}' gives no values: follow it with keys, e.g. at {} ior 1.5",
                                                 at->args.empty() ? "" : at->args[0].text,
                                                 at->args.empty() ? "0" : at->args[0].text));
        };
        for (auto& c : item.children) {
            if (c.hasBlock || !c.nested.empty()) {
                sink_.error(c.hasBlock ? c.blockLoc : c.nested.front().loc,
                            fmt::format("'{}' does not take a block", c.keyword));
                continue;
            }
            if (c.keyword == "at") {
                closePoint();
                const bool good = numbers(c, 1);
                if (good && at && atGood && !(c.args[0].number > atValue))
                    sink_.error(c.args[0].loc, fmt::format("'at' values must increase: {} follows {} (at {})",
                                                           c.args[0].text, formatNumber(atValue), where(at->loc)));
                else if (good) {
                    atValue = c.args[0].number;
                    atGood = true;
                }
                at = &c;
                atGaveValues = false;
                atKeys.clear();
                continue;
            }
            int key = -1;
            for (int k = 0; k < kTransferKeys; ++k)
                if (c.keyword == transferKeyName(TransferKey(k))) key = k;
            if (key < 0) {
                unknown(c, known, "in 'transfer'");
                continue;
            }
            if (!at) {
                sink_.error(c.loc, fmt::format("'{}' before the first 'at' in 'transfer': say where it holds, "
                                               "e.g. at 0 {} ...", c.keyword, c.keyword));
                continue;
            }
            atGaveValues = true;
            if (!atKeys.insert(c.keyword).second) {
                sink_.error(c.loc, fmt::format("duplicate '{}' at {} (one value per key and point)", c.keyword,
                                               at->args.empty() ? "" : at->args[0].text));
                continue;
            }
            const bool isIor = TransferKey(key) == TransferKey::Ior;
            if (!numbers(c, isIor ? 1 : 3)) continue;
            if (isIor ? !positive(&c) : !nonNegative(&c)) continue;
            if (!atGood) continue;  // reported at the `at`
            auto& points = t.keys[std::size_t(key)];
            if (int(points.size()) == kMaxTransferPoints) {
                sink_.error(c.loc, fmt::format("'transfer' gives '{}' at more than {} points", c.keyword,
                                               kMaxTransferPoints));
                continue;
            }
            TransferPoint point;
            point.at = atValue;
            point.value = isIor ? glm::dvec3(num(c)) : vec(c);
            point.loc = c.loc;
            points.push_back(point);
        }
        closePoint();
        if (!t.given() && !at) sink_.error(item.loc, "'transfer' is empty: give points, e.g. transfer { at 0 ior 1.5  at 0.3 ior 1.6 }");
        return t;
    }

    // Whether `item` holds exactly `count` finite numbers (a located error when not).
    bool numbers(const SyntaxItem& item, std::size_t count) {
        for (auto& a : item.args) {
            if (a.isString || a.isWord) {
                sink_.error(a.loc, a.isWord && spellsNonFinite(a.text)
                                       ? fmt::format("'{}' takes finite numbers only, got {}", item.keyword, a.text)
                                       : fmt::format("'{}' takes numbers, got '{}'", item.keyword, a.text));
                return false;
            }
            if (std::abs(a.number) > kMaxMagnitude) {
                sink_.error(a.loc, fmt::format("'{}' is too large (magnitude at most 1e30), got {}", item.keyword, a.text));
                return false;
            }
        }
        if (item.args.size() != count) {
            sink_.error(item.loc, fmt::format("'{}' takes {} number{} in 'transfer', got {}", item.keyword, count,
                                              count == 1 ? "" : "s", item.args.size()));
            return false;
        }
        return true;
    }

    // The index of the material a `material NAME` argument names, marked used; -1 with a located
    // error where no material has that name.
    int namedMaterial(const SyntaxValue& name) {
        auto found = materialIndex_.find(name.text);
        if (found == materialIndex_.end()) {
            std::vector<std::string> known;
            for (auto& mat : scene_.materials) known.push_back(mat.name);
            sink_.error(name.loc, fmt::format("undefined material '{}'{}", name.text, didYouMean(name.text, known)));
            return -1;
        }
        materialUsed_[found->second] = true;
        return found->second;
    }

    // ---- objects, trees and shapes -------------------------------------------------------------

    void object(const SyntaxItem& item) {
        std::string name = statementForm(item, true);
        Object obj;
        obj.name = name;
        const std::string label = name.empty() ? std::string("object") : fmt::format("object '{}'", name);
        obj.loc = item.loc;
        Params p(item, detail::blockSpecs("object"), sink_);
        const SyntaxItem* shapeItem = nullptr;
        quadrics::Transform transform;
        bool transformOk = true;
        for (auto& c : item.children) {
            if (p.take(c)) continue;
            if (contains(kShapeKeywords, c.keyword) || contains(kTreeKeywords, c.keyword)) {
                if (shapeItem) {
                    sink_.error(c.loc, fmt::format("{} has more than one shape; combine them with "
                                                   "union, intersect or subtract", label));
                    continue;
                }
                shapeItem = &c;
            } else if (contains(kTransformKeywords, c.keyword)) {
                transformOk &= applyTransform(c, transform);
            } else {
                unknown(c, concat({&kShapeKeywords, &kTreeKeywords, &kTransformKeywords, &kMaterialKeyword}),
                        "in 'object'");
            }
        }
        p.requireAll(label);
        if (auto* it = p.good("material")) {
            const int found = namedMaterial(it->args[0]);
            if (found >= 0) obj.material = found;
        }
        if (!shapeItem) {
            sink_.error(item.loc, fmt::format("{} has no shape", label));
        } else if (transformOk) {
            obj.root = node(*shapeItem, transform);
        }
        if (!claimName(item, name, "object")) return;
        scene_.objects.push_back(std::move(obj));
    }

    bool syntaxErrorAt(const FileLoc& loc) const {
        return std::any_of(tree_.diagnostics.begin(), tree_.diagnostics.end(), [&](const Diagnostic& d) {
            return d.isError() && d.loc.line == loc.line && d.loc.column == loc.column;
        });
    }

    // Objects and meshes share one namespace. False (reported) when the name is taken or empty.
    bool claimName(const SyntaxItem& item, const std::string& name, const char* kind) {
        if (name.empty()) return false;
        if (auto found = objectLoc_.find(name); found != objectLoc_.end()) {
            const auto& [loc, firstKind] = found->second;
            if (firstKind == kind)
                sink_.error(item.args[0].loc,
                            fmt::format("duplicate {} '{}' (first defined at {})", kind, name, where(loc)));
            else
                sink_.error(item.args[0].loc, fmt::format("duplicate name '{}': {} '{}' is defined at {} (objects and "
                                                          "meshes share their names)",
                                                          name, firstKind, name, where(loc)));
            return false;
        }
        objectLoc_[name] = {item.loc, kind};
        return true;
    }

    // ---- meshes --------------------------------------------------------------------------------

    // `mesh NAME { file "..." [material M] [scale|rotate|translate]... }`: the model is read here,
    // so that every loader of scenes has it (in world space, the transforms applied).
    void mesh(const SyntaxItem& item) {
        std::string name = statementForm(item, true);
        const std::string label = name.empty() ? std::string("mesh") : fmt::format("mesh '{}'", name);
        Mesh mesh;
        mesh.name = name;
        mesh.loc = item.loc;
        Params p(item, detail::blockSpecs("mesh"), sink_);
        quadrics::Transform transform;
        bool ok = true;
        for (auto& c : item.children) {
            if (p.take(c)) continue;
            if (contains(kTransformKeywords, c.keyword)) {
                ok &= applyTransform(c, transform);
            } else {
                std::vector<std::string> known = p.names();
                known.insert(known.end(), kTransformKeywords.begin(), kTransformKeywords.end());
                unknown(c, known, "in 'mesh'");
            }
        }
        p.requireAll(label);
        if (auto* it = p.good("material")) {
            const std::string& m = it->args[0].text;
            const int found = namedMaterial(it->args[0]);
            if (found < 0) {
                ok = false;
            } else if (scene_.materials[std::size_t(found)].transparent) {
                sink_.error(it->args[0].loc, fmt::format("{}: material '{}' is transparent (it has 'ior'); a mesh is "
                                                         "opaque and takes an opaque material",
                                                         label, m));
                ok = false;
            } else {
                mesh.material = found;
            }
        } else if (p.given("material")) {
            ok = false;
        }
        // The model is read even where the rest of the statement has errors, so that its own are
        // reported with them.
        const SyntaxItem* file = p.good("file");
        bool fileOk = file != nullptr;
        if (file && syntaxErrorAt(file->args[0].loc)) {
            fileOk = false;  // an unterminated string: the lexer said so, and it names no file
        } else if (file && file->args[0].text.empty()) {
            sink_.error(file->args[0].loc, fmt::format("{}: 'file' must not be empty", label));
            fileOk = false;
        }
        ok = ok && fileOk;
        if (fileOk) {
            mesh.file = file->args[0].text;
            mesh.transform = transform.forward;
            const SyntaxValue& value = file->args[0];
            std::filesystem::path path(mesh.file);
            if (path.is_relative() && !tree_.directory.empty()) path = std::filesystem::path(tree_.directory) / path;
            const std::string resolved = path.lexically_normal().string();
            GltfLoad model = loadGltf(resolved, mesh.transform);
            if (!model.mesh) {
                sink_.error(value.loc, fmt::format("{}: {}", label, model.error));
                ok = false;
            } else if (!model.ignored.empty()) {
                std::string list;
                for (auto& feature : model.ignored) list += (list.empty() ? "" : ", ") + feature;
                sink_.warning(value.loc, fmt::format("{}: '{}' has what a mesh does not read, ignored: {}", label,
                                                     resolved, list));
            }
            if (model.mesh && !(inRange(model.mesh->boxMin) && inRange(model.mesh->boxMax))) {
                sink_.error(value.loc, fmt::format("{} is out of range after its transforms (beyond 1e30)", label));
                ok = false;
            }
            mesh.model = std::move(model.mesh);
        }
        if (!claimName(item, name, "mesh") || !ok) return;
        scene_.meshes.push_back(std::move(mesh));
    }

    // Applies one translate/rotate/scale item after `t`; false when it was invalid.
    bool applyTransform(const SyntaxItem& c, quadrics::Transform& t) {
        ParamSpec spec = detail::transformSpec(c.keyword);
        // A fresh table per item: transforms may repeat.
        SyntaxItem owner;
        Params p(owner, {spec}, sink_);
        p.take(c);
        if (!p.good(c.keyword)) return false;
        if (c.keyword == "translate") {
            t.translate(vec(c));
        } else if (c.keyword == "rotate") {
            glm::dvec3 axis = vec(c);
            double largest = std::max({std::abs(axis.x), std::abs(axis.y), std::abs(axis.z)});
            if (!(largest > 0.0)) {
                sink_.error(c.loc, "'rotate' axis must not be zero-length");
                return false;
            }
            t.rotate(axis / largest, num(c, 3));
        } else {
            glm::dvec3 s = c.args.size() == 1 ? glm::dvec3(num(c)) : vec(c);
            for (auto& a : c.args)
                if (a.number == 0.0) {
                    sink_.error(a.loc, fmt::format("'scale' must not be zero, got {}", a.text));
                    return false;
                }
            t.scale(s);
        }
        return true;
    }

    // Transforms inside a shape or tree block apply to it before the enclosing ones.
    quadrics::Transform localTransform(const SyntaxItem& item, const quadrics::Transform& outer, bool& ok) {
        quadrics::Transform local;
        for (auto& c : item.children)
            if (contains(kTransformKeywords, c.keyword)) ok &= applyTransform(c, local);
        return local.then(outer);
    }

    // (Depth is bounded by the parser's nesting limit.)
    Node node(const SyntaxItem& item, const quadrics::Transform& outer) {
        Node n;
        n.loc = item.loc;
        if (item.skipped) return n;  // the parser reported it
        if (contains(kShapeKeywords, item.keyword)) {
            n.op = NodeOp::Shape;
            n.shape = shape(item, outer, true);
            return n;
        }
        n.op = item.keyword == "union" ? NodeOp::Union : item.keyword == "intersect" ? NodeOp::Intersect : NodeOp::Subtract;
        statementForm(item, false);
        bool ok = true;
        quadrics::Transform t = localTransform(item, outer, ok);
        for (auto& c : item.children) {
            if (contains(kTransformKeywords, c.keyword)) continue;
            if (contains(kShapeKeywords, c.keyword) || contains(kTreeKeywords, c.keyword)) {
                if (ok) n.children.push_back(node(c, t));
                else n.children.emplace_back();
            } else {
                unknown(c, concat({&kShapeKeywords, &kTreeKeywords, &kTransformKeywords}),
                        fmt::format("in '{}'", item.keyword));
            }
        }
        if (n.children.empty() && item.hasBlock)
            sink_.error(item.loc, fmt::format("'{}' has no shapes", item.keyword));
        else if (n.op == NodeOp::Subtract && n.children.size() == 1)
            sink_.error(item.loc, "'subtract' needs at least two parts: what to keep, then what to cut away");
        return n;
    }

    static ShapeKind kindOf(const std::string& k) {
        if (k == "sphere") return ShapeKind::Sphere;
        if (k == "ellipsoid") return ShapeKind::Ellipsoid;
        if (k == "cylinder") return ShapeKind::Cylinder;
        if (k == "cone") return ShapeKind::Cone;
        if (k == "paraboloid") return ShapeKind::Paraboloid;
        if (k == "plane") return ShapeKind::Plane;
        return ShapeKind::General;
    }

    // The object-space quadric of a shape item; nullopt when a value was invalid.
    std::optional<Quadric> baseQuadric(ShapeKind kind, const Params& p, glm::dvec3& center, glm::dvec3& radii) {
        bool ok = true;
        auto v3 = [&](const char* k) -> glm::dvec3 {
            auto* it = p.good(k);
            if (!it) { ok = false; return glm::dvec3(0.0); }
            return vec(*it);
        };
        auto pos = [&](const char* k) -> double {
            auto* it = p.good(k);
            if (!it) { ok = false; return 1.0; }
            for (std::size_t i = 0; i < it->args.size(); ++i)
                if (!positive(it, i)) ok = false;
            return num(*it);
        };
        auto dir = [&](const char* k) -> glm::dvec3 {
            auto* it = p.good(k);
            if (!it) { ok = false; return glm::dvec3(0.0, 0.0, 1.0); }
            auto d = direction(it);
            if (!d) { ok = false; return glm::dvec3(0.0, 0.0, 1.0); }
            return *d;
        };
        switch (kind) {
            case ShapeKind::Sphere: {
                center = v3("center");
                double r = pos("radius");
                radii = glm::dvec3(r);
                if (!ok) return std::nullopt;
                return quadrics::sphere(center, r);
            }
            case ShapeKind::Ellipsoid: {
                center = v3("center");
                pos("radii");
                if (auto* it = p.good("radii")) radii = vec(*it);
                if (!ok) return std::nullopt;
                return quadrics::ellipsoid(center, radii);
            }
            case ShapeKind::Cylinder: {
                glm::dvec3 c = v3("center"), a = dir("axis");
                double r = pos("radius");
                if (!ok) return std::nullopt;
                return quadrics::cylinder(c, a, r);
            }
            case ShapeKind::Cone: {
                glm::dvec3 c = v3("apex"), a = dir("axis");
                double angle = 45.0;
                if (auto* it = p.good("angle")) {
                    if (inRange(it, 0.0, true, 90.0, true, " degrees")) angle = num(*it);
                    else ok = false;
                } else {
                    ok = false;
                }
                if (!ok) return std::nullopt;
                return quadrics::cone(c, a, angle);
            }
            case ShapeKind::Paraboloid: {
                glm::dvec3 c = v3("vertex"), a = dir("axis");
                double f = pos("focal");
                if (!ok) return std::nullopt;
                return quadrics::paraboloid(c, a, f);
            }
            case ShapeKind::Plane: {
                glm::dvec3 c = v3("point"), n = dir("normal");
                if (!ok) return std::nullopt;
                return quadrics::plane(c, n);
            }
            case ShapeKind::General: {
                double k[10];
                const char* names[10] = {"xx", "yy", "zz", "xy", "yz", "xz", "x", "y", "z", "c"};
                bool nonConstant = false;
                for (int i = 0; i < 10; ++i) {
                    auto* it = p.good(names[i]);
                    k[i] = it ? num(*it) : 0.0;
                    if (p.given(names[i]) && !it) ok = false;
                    if (i < 9 && k[i] != 0.0) nonConstant = true;
                }
                if (!ok) return std::nullopt;
                if (!nonConstant) {
                    sink_.error(currentShapeLoc_, "'quadric' is constant: give at least one of xx yy zz xy yz xz x y z");
                    return std::nullopt;
                }
                return quadrics::general(k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8], k[9]);
            }
        }
        return std::nullopt;
    }

    static bool inRange(double v) { return std::abs(v) <= kMaxMagnitude; }  // false for NaN and inf
    static bool inRange(const Quadric& q) {
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j)
                if (!inRange(q.m[i][j])) return false;
        return true;
    }
    static bool inRange(const glm::dvec3& v) { return inRange(v.x) && inRange(v.y) && inRange(v.z); }

    static void unite(glm::dvec3& lo, glm::dvec3& hi, const glm::dvec3& lo2, const glm::dvec3& hi2) {
        lo = glm::min(lo, lo2);
        hi = glm::max(hi, hi2);
    }

    Shape shape(const SyntaxItem& item, const quadrics::Transform& outer, bool allowPerturb) {
        Shape s;
        s.kind = kindOf(item.keyword);
        s.loc = item.loc;
        if (item.skipped) return s;  // the parser reported it
        statementForm(item, false);
        Params p(item, detail::blockSpecs(item.keyword), sink_);
        std::vector<const SyntaxItem*> perturbs;
        bool ok = true;
        quadrics::Transform t = localTransform(item, outer, ok);
        for (auto& c : item.children) {
            if (p.take(c) || contains(kTransformKeywords, c.keyword)) continue;
            if (c.keyword == "perturb") {
                if (allowPerturb) perturbs.push_back(&c);
                else sink_.error(c.loc, "a perturbation cannot itself be perturbed");
                continue;
            }
            std::vector<std::string> known = p.names();
            known.insert(known.end(), kTransformKeywords.begin(), kTransformKeywords.end());
            if (allowPerturb) known.push_back("perturb");
            unknown(c, known, fmt::format("in '{}'", item.keyword));
        }
        p.requireAll(fmt::format("'{}'", item.keyword));
        glm::dvec3 center(0.0), radii(1.0);
        currentShapeLoc_ = item.loc;
        std::optional<Quadric> q = baseQuadric(s.kind, p, center, radii);
        if (q && ok) {
            s.q = quadrics::transformed(*q, t.inverse);
            if (s.kind == ShapeKind::Sphere || s.kind == ShapeKind::Ellipsoid) {
                s.bounded = true;
                quadrics::ellipsoidBox(center, radii, t.forward, s.boxMin, s.boxMax);
            }
            if (!inRange(s.q) || !inRange(s.boxMin) || !inRange(s.boxMax)) {
                sink_.error(item.loc, fmt::format("'{}' is out of range after its transforms (a coefficient beyond "
                                                  "1e30: values too large or too small)",
                                                  item.keyword));
            }
        }
        for (auto* pi : perturbs) {
            Perturbation pert;
            pert.loc = pi->loc;
            bool pok = true;
            if (pi->args.size() == 1 && pi->args[0].isWord && spellsNonFinite(pi->args[0].text)) {
                sink_.error(pi->args[0].loc,
                            fmt::format("'perturb' factor must be a finite number, got {}", pi->args[0].text));
                pok = false;
            } else if (pi->args.size() != 1 || pi->args[0].isWord) {
                sink_.error(pi->loc, fmt::format("'perturb' takes 1 number (the form factor) before its shape, got {}",
                                                 pi->args.size()));
                pok = false;
            } else if (!inRange(pi->args[0].number)) {
                sink_.error(pi->args[0].loc, fmt::format("'perturb' factor is too large (magnitude at most 1e30), got {}",
                                                         pi->args[0].text));
                pok = false;
            } else {
                pert.factor = pi->args[0].number;
            }
            if (pi->hasBlock) sink_.error(pi->blockLoc, "'perturb' needs a shape before its block");
            if (pi->nested.empty()) {
                sink_.error(pi->loc, "'perturb' needs a shape, e.g. 'perturb 0.5 sphere { center 0 0 0 radius 1 }'");
                continue;
            }
            const SyntaxItem& ps = pi->nested.front();
            if (!contains(kShapeKeywords, ps.keyword)) {
                unknown(ps, kShapeKeywords, "in 'perturb'");
                continue;
            }
            Shape inner = shape(ps, t, false);
            if (!pok) continue;
            pert.kind = inner.kind;
            pert.q = inner.q;
            if (pert.factor > 0.0) {
                if (inner.bounded) unite(s.boxMin, s.boxMax, inner.boxMin, inner.boxMax);
                else s.bounded = false;
            }
            s.perturbations.push_back(pert);
        }
        if (s.kind != ShapeKind::Sphere && s.kind != ShapeKind::Ellipsoid) s.bounded = false;
        if (!s.bounded) s.boxMin = s.boxMax = glm::dvec3(0.0);
        return s;
    }

    const SyntaxTree& tree_;
    DiagnosticSink& sink_;
    Scene scene_;
    const SyntaxItem* renderSeen_ = nullptr;
    const SyntaxItem* cameraSeen_ = nullptr;
    const SyntaxItem* environmentSeen_ = nullptr;
    const SyntaxItem* boundsSeen_ = nullptr;
    bool cameraValid_ = false;
    int extraLights_ = 0;
    std::vector<bool> lightDirectionOk_;
    std::vector<FileLoc> lightDirectionLoc_;
    std::map<std::string, int> materialIndex_;
    std::vector<bool> materialUsed_;
    std::map<std::string, std::pair<FileLoc, std::string>> objectLoc_;  // object and mesh names: where, which
    FileLoc currentShapeLoc_;
};

}  // namespace

namespace detail {

std::vector<ParamSpec> blockSpecs(const std::string& keyword) {
    if (keyword == "render") return renderSpecs();
    if (keyword == "camera") return {{"eye", 3, -1, true}, {"target", 3, -1, true}, {"up", 3, -1, false}, {"fov", 1, -1, false}};
    if (keyword == "light") return {{"direction", 3, -1, true}, {"irradiance", 3, -1, true}, {"frame", 1, -1, false, true}};
    if (keyword == "environment") return {{"radiance", 3, -1, true}};
    if (keyword == "bounds") return {{"min", 3, -1, true}, {"max", 3, -1, true}};
    if (keyword == "material")
        return {{"ior", 1, -1, false}, {"absorption", 3, -1, false}, {"roughness", 1, -1, false},
                {"albedo", 3, -1, false}, {"schlick", 1, -1, false}, {"coat", 1, -1, false},
                {"subsurface", 1, -1, false}, {"scattering", 3, -1, false}, {"phase", 1, -1, false},
                {"emission", 3, -1, false}, {"metal", 3, -1, false}};
    if (keyword == "object") return {{"material", 1, -1, true, true}};
    if (keyword == "mesh") return {{"file", 1, -1, true, false, true}, {"material", 1, -1, false, true}};
    if (keyword == "sphere") return {{"center", 3, -1, true}, {"radius", 1, -1, true}};
    if (keyword == "ellipsoid") return {{"center", 3, -1, true}, {"radii", 3, -1, true}};
    if (keyword == "cylinder") return {{"center", 3, -1, true}, {"axis", 3, -1, true}, {"radius", 1, -1, true}};
    if (keyword == "cone") return {{"apex", 3, -1, true}, {"axis", 3, -1, true}, {"angle", 1, -1, true}};
    if (keyword == "paraboloid") return {{"vertex", 3, -1, true}, {"axis", 3, -1, true}, {"focal", 1, -1, true}};
    if (keyword == "plane") return {{"point", 3, -1, true}, {"normal", 3, -1, true}};
    if (keyword == "quadric") {
        std::vector<ParamSpec> s;
        for (auto* k : {"xx", "yy", "zz", "xy", "yz", "xz", "x", "y", "z", "c"}) s.push_back({k, 1, -1, false});
        return s;
    }
    return {};
}

ParamSpec transformSpec(const std::string& keyword) {
    if (keyword == "translate") return {"translate", 3, -1, false};
    if (keyword == "rotate") return {"rotate", 4, -1, false};
    return {"scale", 1, 3, false};
}

bool isShapeKeyword(const std::string& keyword) { return contains(kShapeKeywords, keyword); }
bool isTreeKeyword(const std::string& keyword) { return contains(kTreeKeywords, keyword); }

}  // namespace detail

LoadResult buildScene(const SyntaxTree& tree) {
    DiagnosticSink sink;
    for (auto& d : tree.diagnostics) sink.add(d);
    std::optional<Scene> scene;
    // Input that is not text has nothing further worth saying about it.
    if (tree.isText) scene = Builder(tree, sink).run();
    LoadResult result;
    result.diagnostics = sink.finish();
    if (!sink.hasErrors()) result.scene = std::move(scene);
    return result;
}

}  // namespace caustica
