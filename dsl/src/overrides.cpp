#include "caustica/dsl/overrides.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "caustica/dsl/diagnostics.hpp"
#include "caustica/dsl/format.hpp"
#include "caustica/dsl/lexer.hpp"
#include "validate_util.hpp"

namespace caustica {

const std::vector<std::string>& overrideKeys() {
    static const std::vector<std::string> keys = {"width", "height", "slices", "filter", "light_scale", "max_gain", "gather", "deposits",
                                                  "quality", "error", "budget"};
    return keys;
}

namespace detail {

std::vector<ParamSpec> renderSpecs() {
    std::vector<ParamSpec> s;
    for (auto& k : overrideKeys()) s.push_back({k.c_str(), 1, -1, false, k == "quality"});
    return s;
}

std::string applyRenderValue(RenderSettings& r, const std::string& key, double value, const std::string& spelling) {
    auto whole = [&](int& field, int max) -> std::string {
        if (!(value >= 1.0 && value <= max && value == std::floor(value)))
            return fmt::format("'{}' must be a whole number from 1 to {}, got {}", key, max, spelling);
        field = static_cast<int>(value);
        return {};
    };
    auto real = [&](double& field, double lo, bool loOpen, double hi) -> std::string {
        bool good = (loOpen ? value > lo : value >= lo) && value <= hi;
        if (!good)
            return fmt::format("'{}' must be in {}{}, {}], got {}", key, loOpen ? '(' : '[', formatNumber(lo),
                               formatNumber(hi), spelling);
        field = value;
        return {};
    };
    if (key == "width") return whole(r.width, kMaxImageSize);
    if (key == "height") return whole(r.height, kMaxImageSize);
    if (key == "slices") return whole(r.slices, kMaxSlices);
    if (key == "filter") return real(r.filter, 0.0, false, kMaxFilter);
    if (key == "light_scale") return real(r.lightScale, 0.0, true, kMaxLightScale);
    if (key == "max_gain") return real(r.maxGain, 0.0, true, kMaxGain);
    if (key == "error") return real(r.targetError, 0.0, true, kMaxTargetError);
    if (key == "budget") return real(r.budgetMs, 0.0, true, kMaxBudgetMs);
    if (key == "gather") {
        if (value != 0.0 && value != 1.0) return fmt::format("'gather' must be 0 or 1, got {}", spelling);
        r.gather = value == 1.0;
        return {};
    }
    if (key == "deposits") {
        if (value != 0.0 && value != 1.0) return fmt::format("'deposits' must be 0 or 1, got {}", spelling);
        r.deposits = value == 1.0;
        return {};
    }
    return fmt::format("unknown render parameter '{}'", key);
}

std::string applyQualityName(RenderSettings& r, const std::string& name) {
    if (name == "auto" || name == "fixed") {
        r.autoQuality = name == "auto";
        return {};
    }
    return fmt::format("'quality' must be auto or fixed, got '{}'{}", name, didYouMean(name, {"auto", "fixed"}));
}

}  // namespace detail

void applyOverride(Scene& scene, const std::string& key, const std::string& value) {
    const auto& keys = overrideKeys();
    if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
        std::string known;
        for (auto& k : keys) known += (known.empty() ? "" : ", ") + k;
        throw std::invalid_argument(fmt::format("--set {}: unknown key '{}'{} (known keys: {})", key, key,
                                                didYouMean(key, keys), known));
    }
    if (key == "quality") {
        RenderSettings r = scene.render;
        std::string problem = detail::applyQualityName(r, value);
        if (!problem.empty()) throw std::invalid_argument(fmt::format("--set {}={}: {}", key, value, problem));
        scene.render = r;
        return;
    }
    double number = 0.0;
    const char* first = value.data();
    const char* last = value.data() + value.size();
    if (first != last && *first == '+') ++first;
    auto result = std::from_chars(first, last, number);
    if (value.empty() || result.ec != std::errc() || result.ptr != last || !std::isfinite(number))
        throw std::invalid_argument(fmt::format("--set {}={}: '{}' is not a number", key, value, value));
    RenderSettings r = scene.render;
    std::string problem = detail::applyRenderValue(r, key, number, value);
    if (!problem.empty()) throw std::invalid_argument(fmt::format("--set {}={}: {}", key, value, problem));
    scene.render = r;
}

void applyOverride(Scene& scene, const std::string& assignment) {
    auto eq = assignment.find('=');
    if (eq == std::string::npos)
        throw std::invalid_argument(fmt::format("--set '{}': expected key=value", assignment));
    applyOverride(scene, assignment.substr(0, eq), assignment.substr(eq + 1));
}

// ---- overrides of the syntax tree ---------------------------------------------------------------

namespace {

// Why an override names nothing in the tree; becomes a diagnostic at the override's label.
struct PathError {
    std::string message;
};

bool contains(const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
}

std::string joined(const std::vector<std::string>& v) {
    std::string out;
    for (auto& s : v) out += (out.empty() ? "" : ", ") + s;
    return out;
}

std::string joinedOr(const std::vector<std::string>& v) {
    std::string out;
    for (std::size_t i = 0; i < v.size(); ++i) out += (i == 0 ? "" : i + 1 == v.size() ? " or " : ", ") + v[i];
    return out;
}

std::vector<std::string> split(const std::string& path) {
    std::vector<std::string> steps;
    std::size_t start = 0;
    while (true) {
        std::size_t dot = path.find('.', start);
        steps.push_back(path.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
        if (dot == std::string::npos) return steps;
        start = dot + 1;
    }
}

// A zero-based index: digits only.
std::optional<std::size_t> index(const std::string& step) {
    if (step.empty() || step.size() > 6 || !std::all_of(step.begin(), step.end(), [](char c) { return c >= '0' && c <= '9'; }))
        return std::nullopt;
    return std::stoul(step);
}

std::vector<std::string> parameterNames(const std::string& block) {
    std::vector<std::string> names;
    for (auto& spec : detail::blockSpecs(block)) names.push_back(spec.name);
    return names;
}

std::vector<std::string> prefixed(const std::string& prefix, const std::vector<std::string>& keys) {
    std::vector<std::string> out;
    for (auto& k : keys) out.push_back(prefix + "." + k);
    return out;
}

const std::vector<std::string> kTransforms = {"translate", "rotate", "scale"};

// Shape items of a block in depth-first order, as the validator numbers them (Node order).
void collectShapes(SyntaxItem& item, std::vector<SyntaxItem*>& out) {
    if (detail::isShapeKeyword(item.keyword)) {
        out.push_back(&item);
        return;
    }
    for (auto& c : item.children)
        if (detail::isShapeKeyword(c.keyword) || detail::isTreeKeyword(c.keyword)) collectShapes(c, out);
}

class Applier {
public:
    Applier(SyntaxTree& tree, const Override& o) : tree_(tree), o_(o), loc_{o.label, 0, 0} {}

    void run() {
        if (!o_.value) throw PathError{"expected PATH=VALUE, e.g. camera.fov=30 or material.glass.ior=1.33"};
        steps_ = split(o_.path);
        for (auto& step : steps_)
            if (step.empty()) throw PathError{fmt::format("'{}' is not a path: {}", o_.path, kPaths)};
        values_ = parseValues();
        const std::string& head = steps_[0];
        if (steps_.size() == 1 && contains(overrideKeys(), head)) return setParameter(block("render"), head, "render");
        if (head == "render" || head == "camera" || head == "environment" || head == "bounds") return simpleBlock(head);
        if (head == "light") return light();
        if (head == "material") return material();
        if (head == "object") return object();
        if (head == "mesh") return mesh();
        std::vector<std::string> known = {"render", "camera", "light", "environment", "bounds", "material", "object", "mesh"};
        std::vector<std::string> suggest = known;
        suggest.insert(suggest.end(), overrideKeys().begin(), overrideKeys().end());
        throw PathError{fmt::format("unknown key '{}'{} ({})", o_.path, didYouMean(head, suggest), kPaths)};
    }

private:
    static constexpr const char* kPaths =
        "a path is a render key (width, height, slices, filter, light_scale, max_gain, gather, deposits, quality, "
        "error, budget) or "
        "render.KEY, camera.KEY, light.N.KEY, environment.radiance, bounds.min, bounds.max, material.NAME.KEY, "
        "object.NAME.KEY, object.NAME.shape.N.KEY, mesh.NAME.KEY";

    // The value's numbers (commas or spaces between them) or its one name, located at the label.
    std::vector<SyntaxValue> parseValues() const {
        std::string text = *o_.value;
        std::replace(text.begin(), text.end(), ',', ' ');
        TokenList tokens = tokenize(text, o_.label);
        if (!tokens.diagnostics.empty())
            throw PathError{fmt::format("bad value '{}': {}", *o_.value, tokens.diagnostics.front().message)};
        std::vector<SyntaxValue> values;
        for (auto& t : tokens.tokens) {
            if (t.kind == TokenKind::End) break;
            if (t.kind != TokenKind::Number && t.kind != TokenKind::Word)
                throw PathError{fmt::format("bad value '{}': give numbers separated by commas or spaces, or a name",
                                            *o_.value)};
            values.push_back({t.kind == TokenKind::Word, t.number, t.text, loc_});
        }
        if (values.empty()) throw PathError{"no value after '='"};
        return values;
    }

    void expectLength(std::size_t n, const std::string& what, const std::vector<std::string>& valid) const {
        if (steps_.size() == n) return;
        if (steps_.size() < n) throw PathError{fmt::format("{} needs a key: {}", what, joined(valid))};
        throw PathError{fmt::format("'{}' has nothing inside it to set ({} takes one of: {})", steps_[n - 1], what,
                                    joined(valid))};
    }

    void unknownKey(const std::string& key, const std::string& what, const std::vector<std::string>& keys,
                    const std::vector<std::string>& valid) const {
        throw PathError{fmt::format("{} has no '{}'{} (valid: {})", what, key, didYouMean(key, keys), joined(valid))};
    }

    // The first top-level statement `keyword` (there is at most one valid one); added when missing.
    SyntaxItem& block(const std::string& keyword) {
        for (auto& item : tree_.items)
            if (item.keyword == keyword) return item;
        SyntaxItem item;
        item.keyword = keyword;
        item.loc = item.blockLoc = loc_;
        item.hasBlock = true;
        // A block the language requires parameters of starts from the values it means without one.
        auto add = [&](const char* key, double x, double y, double z) {
            SyntaxItem p;
            p.keyword = key;
            p.loc = loc_;
            for (double v : {x, y, z}) p.args.push_back({false, v, formatNumber(v), loc_});
            item.children.push_back(std::move(p));
        };
        const Scene defaults;
        if (keyword == "camera") {
            add("eye", defaults.camera.eye.x, defaults.camera.eye.y, defaults.camera.eye.z);
            add("target", defaults.camera.target.x, defaults.camera.target.y, defaults.camera.target.z);
        } else if (keyword == "bounds") {
            add("min", defaults.bounds.min.x, defaults.bounds.min.y, defaults.bounds.min.z);
            add("max", defaults.bounds.max.x, defaults.bounds.max.y, defaults.bounds.max.z);
        }
        tree_.items.push_back(std::move(item));
        return tree_.items.back();
    }

    // Replaces the parameter's values (its first occurrence) or adds it.
    void setParameter(SyntaxItem& owner, const std::string& key, const std::string& blockKeyword) {
        std::vector<std::string> keys = parameterNames(blockKeyword);
        if (!contains(keys, key)) unknownKey(key, fmt::format("'{}'", blockKeyword), keys, keys);
        put(owner, key);
    }

    void put(SyntaxItem& owner, const std::string& key) {
        for (auto& c : owner.children) {
            if (c.keyword != key) continue;
            replace(c);
            return;
        }
        SyntaxItem p;
        p.keyword = key;
        replace(p);
        owner.children.push_back(std::move(p));
    }

    void replace(SyntaxItem& item) const {
        item.args = values_;
        item.loc = loc_;
        item.nested.clear();
        item.children.clear();
        item.hasBlock = false;
    }

    // translate, rotate or scale of a block: replaces the block's one such transform, or adds one
    // after the others (so it applies last); a block with several is refused (order would be lost).
    void setTransform(SyntaxItem& owner, const std::string& key, const std::string& what) {
        SyntaxItem* found = nullptr;
        int count = 0;
        for (auto& c : owner.children)
            if (c.keyword == key) found = count++ == 0 ? &c : found;
        if (count > 1)
            throw PathError{fmt::format("{} has {} '{}' transforms; a --set value replaces only a single one", what,
                                        count, key)};
        if (found) return replace(*found);
        SyntaxItem t;
        t.keyword = key;
        replace(t);
        owner.children.push_back(std::move(t));
    }

    void simpleBlock(const std::string& keyword) {
        std::vector<std::string> keys = parameterNames(keyword);
        expectLength(2, fmt::format("'{}'", keyword), prefixed(keyword, keys));
        if (!contains(keys, steps_[1])) unknownKey(steps_[1], fmt::format("'{}'", keyword), keys, prefixed(keyword, keys));
        put(block(keyword), steps_[1]);
    }

    std::vector<SyntaxItem*> statements(const std::string& keyword) {
        std::vector<SyntaxItem*> out;
        for (auto& item : tree_.items)
            if (item.keyword == keyword) out.push_back(&item);
        return out;
    }

    void light() {
        std::vector<SyntaxItem*> lights = statements("light");
        std::vector<std::string> keys = parameterNames("light");
        std::vector<std::string> lightPaths;
        for (std::size_t i = 0; i < lights.size(); ++i) lightPaths.push_back(fmt::format("light.{}", i));
        if (steps_.size() < 2) throw PathError{fmt::format("'light' needs a light and a key: light.N.{{{}}}", joined(keys))};
        std::size_t at = 1;
        SyntaxItem* target = nullptr;
        if (auto n = index(steps_[1])) {
            if (*n >= lights.size())
                throw PathError{fmt::format("no light {}: the scene has {} light{} ({})", *n, lights.size(),
                                            lights.size() == 1 ? "" : "s", joined(lightPaths))};
            target = lights[*n];
            at = 2;
        } else if (lights.size() == 1) {
            target = lights[0];
        } else {
            if (lights.empty()) throw PathError{"the scene has no light"};
            std::vector<std::string> which;
            for (auto& p : lightPaths) which.push_back(p + "." + steps_[1]);
            throw PathError{fmt::format("the scene has {} lights: say which, {}", lights.size(), joinedOr(which))};
        }
        const std::string prefix = at == 2 ? "light." + steps_[1] : std::string("light");
        expectLength(at + 1, fmt::format("'{}'", prefix), prefixed(prefix, keys));
        if (!contains(keys, steps_[at])) unknownKey(steps_[at], fmt::format("'{}'", prefix), keys, prefixed(prefix, keys));
        put(*target, steps_[at]);
    }

    // The named statement `keyword NAME { ... }`; lists the defined names when there is none.
    SyntaxItem& named(const std::string& keyword) {
        std::vector<std::string> names;
        SyntaxItem* found = nullptr;
        for (auto* item : statements(keyword)) {
            if (item->args.empty() || !item->args[0].isWord) continue;
            names.push_back(item->args[0].text);
            if (!found && item->args[0].text == steps_[1]) found = item;
        }
        if (!found)
            throw PathError{fmt::format("no {} '{}'{} ({}: {})", keyword, steps_[1], didYouMean(steps_[1], names),
                                        keyword == "mesh" ? "meshes" : keyword + "s", names.empty() ? "none" : joined(names))};
        return *found;
    }

    void material() {
        std::vector<std::string> keys = parameterNames("material");
        if (steps_.size() < 2) throw PathError{fmt::format("'material' needs a name and a key: material.NAME.{{{}}}", joined(keys))};
        SyntaxItem& m = named("material");
        const std::string prefix = "material." + steps_[1];
        if (steps_.size() > 2 && steps_[2] == "transfer") return transferPoint(m, prefix + ".transfer");
        expectLength(3, fmt::format("'{}'", prefix), prefixed(prefix, keys));
        if (!contains(keys, steps_[2])) unknownKey(steps_[2], fmt::format("material '{}'", steps_[1]), keys, prefixed(prefix, keys));
        put(m, steps_[2]);
    }

    // material.NAME.transfer.N.KEY: the `at` of the transfer function's point N (the N-th `at`,
    // from 0) or the value of KEY there, replaced or added after that `at`.
    void transferPoint(SyntaxItem& m, const std::string& prefix) {
        const std::vector<std::string> keys = {"at", "ior", "absorption", "scattering", "emission"};
        SyntaxItem* transfer = nullptr;
        for (auto& c : m.children)
            if (c.keyword == "transfer" && c.hasBlock) transfer = transfer ? transfer : &c;
        if (!transfer)
            throw PathError{fmt::format("material '{}' has no transfer block to set a point of", steps_[1])};
        std::vector<std::size_t> ats;
        for (std::size_t i = 0; i < transfer->children.size(); ++i)
            if (transfer->children[i].keyword == "at") ats.push_back(i);
        const std::string form = prefix + ".N.{" + joined(keys) + "}";
        if (steps_.size() != 5) throw PathError{fmt::format("a transfer point is set as {}", form)};
        const auto n = index(steps_[3]);
        if (!n || *n >= ats.size())
            throw PathError{fmt::format("no transfer point '{}': material '{}' has {} (0 to {})", steps_[3], steps_[1],
                                        ats.size(), ats.empty() ? 0 : ats.size() - 1)};
        const std::string& key = steps_[4];
        if (!contains(keys, key)) unknownKey(key, fmt::format("transfer point {}", *n), keys, {form});
        const std::size_t at = ats[*n], end = *n + 1 < ats.size() ? ats[*n + 1] : transfer->children.size();
        if (key == "at") return replace(transfer->children[at]);
        for (std::size_t i = at + 1; i < end; ++i)
            if (transfer->children[i].keyword == key) return replace(transfer->children[i]);
        SyntaxItem p;
        p.keyword = key;
        replace(p);
        transfer->children.insert(transfer->children.begin() + std::ptrdiff_t(at + 1), std::move(p));
    }

    void object() {
        if (steps_.size() < 2)
            throw PathError{"'object' needs a name and a key: object.NAME.{material, translate, rotate, scale, shape}"};
        SyntaxItem& obj = named("object");
        const std::string prefix = "object." + steps_[1];
        const std::string what = fmt::format("object '{}'", steps_[1]);
        std::vector<std::string> keys = {"material", "translate", "rotate", "scale", "shape"};
        std::vector<std::string> valid = prefixed(prefix, {"material", "translate", "rotate", "scale", "shape.N.KEY"});
        expectAtLeast(3, fmt::format("'{}'", prefix), valid);
        const std::string& key = steps_[2];
        if (key == "material") {
            expectLength(3, fmt::format("'{}'", prefix), valid);
            return put(obj, key);
        }
        if (contains(kTransforms, key)) {
            expectLength(3, fmt::format("'{}'", prefix), valid);
            return setTransform(obj, key, what);
        }
        if (key != "shape") unknownKey(key, what, keys, valid);
        std::vector<SyntaxItem*> shapes;
        for (auto& c : obj.children)
            if (detail::isShapeKeyword(c.keyword) || detail::isTreeKeyword(c.keyword)) {
                collectShapes(c, shapes);
                break;  // one shape or tree per object; the validator reports any other
            }
        std::vector<std::string> shapePaths;
        for (std::size_t i = 0; i < shapes.size(); ++i)
            shapePaths.push_back(fmt::format("{}.shape.{} ({})", prefix, i, shapes[i]->keyword));
        if (shapes.empty()) throw PathError{fmt::format("{} has no shape", what)};
        std::size_t at = 3;
        std::size_t n = 0;
        if (at < steps_.size()) {
            if (auto i = index(steps_[at])) {
                if (*i >= shapes.size())
                    throw PathError{fmt::format("{} has no shape {}; its shapes, depth first: {}", what, *i, joined(shapePaths))};
                n = *i;
                ++at;
            } else if (shapes.size() > 1) {
                throw PathError{fmt::format("{} has {} shapes: say which, {}", what, shapes.size(), joined(shapePaths))};
            }
        }
        const std::string shapePrefix = at == 4 ? fmt::format("{}.shape.{}", prefix, n) : prefix + ".shape";
        shape(*shapes[n], at, shapePrefix, fmt::format("{} shape {} ({})", what, n, shapes[n]->keyword), true);
    }

    // A mesh's scene material or its own transform (its file is not set from the command line).
    void mesh() {
        const std::vector<std::string> keys = {"material", "translate", "rotate", "scale"};
        if (steps_.size() < 2)
            throw PathError{fmt::format("'mesh' needs a name and a key: mesh.NAME.{{{}}}", joined(keys))};
        SyntaxItem& m = named("mesh");
        const std::string prefix = "mesh." + steps_[1];
        const std::string what = fmt::format("mesh '{}'", steps_[1]);
        const std::vector<std::string> valid = prefixed(prefix, keys);
        expectLength(3, fmt::format("'{}'", prefix), valid);
        const std::string& key = steps_[2];
        if (!contains(keys, key)) unknownKey(key, what, keys, valid);
        if (key == "material") return put(m, key);
        setTransform(m, key, what);
    }

    void expectAtLeast(std::size_t n, const std::string& what, const std::vector<std::string>& valid) const {
        if (steps_.size() < n) throw PathError{fmt::format("{} needs a key: {}", what, joined(valid))};
    }

    // A shape's parameter, own transform, or perturbation, from step `at` on.
    void shape(SyntaxItem& item, std::size_t at, const std::string& prefix, const std::string& what, bool perturbable) {
        std::vector<std::string> keys = parameterNames(item.keyword);
        std::vector<SyntaxItem*> perturbs;
        for (auto& c : item.children)
            if (c.keyword == "perturb") perturbs.push_back(&c);
        std::vector<std::string> all = keys;
        all.insert(all.end(), kTransforms.begin(), kTransforms.end());
        std::vector<std::string> valid = prefixed(prefix, all);
        if (perturbable && !perturbs.empty()) {
            all.push_back("perturb");
            valid.push_back(fmt::format("{}.perturb.K (K < {}: the form factor)", prefix, perturbs.size()));
            valid.push_back(prefix + ".perturb.K.KEY");
        }
        expectAtLeast(at + 1, fmt::format("'{}'", prefix), valid);
        const std::string& key = steps_[at];
        if (key == "perturb" && perturbable) {
            if (perturbs.empty()) throw PathError{fmt::format("{} has no perturbation", what)};
            std::optional<std::size_t> k;
            if (at + 1 < steps_.size()) k = index(steps_[at + 1]);
            if (!k || *k >= perturbs.size())
                throw PathError{fmt::format("{} has {} perturbation{}: {}.perturb.0{}", what, perturbs.size(),
                                            perturbs.size() == 1 ? "" : "s", prefix,
                                            perturbs.size() > 1 ? fmt::format(" ... {}.perturb.{}", prefix, perturbs.size() - 1) : "")};
            SyntaxItem& p = *perturbs[*k];
            const std::string pPrefix = fmt::format("{}.perturb.{}", prefix, *k);
            if (at + 2 == steps_.size()) {
                // The form factor: the perturbation's own number, before its shape.
                p.args = values_;
                p.loc = loc_;
                return;
            }
            if (p.nested.empty()) throw PathError{fmt::format("{} perturbation {} has no shape", what, *k)};
            return shape(p.nested.front(), at + 2, pPrefix,
                         fmt::format("{} perturbation {} ({})", what, *k, p.nested.front().keyword), false);
        }
        if (!contains(all, key)) unknownKey(key, what, all, valid);
        expectLength(at + 1, fmt::format("'{}'", prefix + "." + key), valid);
        if (contains(kTransforms, key)) return setTransform(item, key, what);
        put(item, key);
    }

    SyntaxTree& tree_;
    const Override& o_;
    FileLoc loc_;
    std::vector<std::string> steps_;
    std::vector<SyntaxValue> values_;
};

}  // namespace

Override setArgument(const std::string& assignment) {
    Override o;
    o.label = "--set " + assignment;
    auto eq = assignment.find('=');
    o.path = assignment.substr(0, eq);
    if (eq != std::string::npos) o.value = assignment.substr(eq + 1);
    return o;
}

std::vector<Diagnostic> applyOverrides(SyntaxTree& tree, const std::vector<Override>& overrides) {
    std::vector<Diagnostic> errors;
    for (const Override& o : overrides) {
        try {
            Applier(tree, o).run();
        } catch (const PathError& e) {
            errors.push_back({Diagnostic::Severity::Error, FileLoc{o.label, 0, 0}, e.message});
        }
    }
    return errors;
}

namespace {

LoadResult buildWithOverrides(SyntaxTree tree, const std::vector<Override>& overrides, SyntaxTree* edited) {
    // Overrides of a file that did not parse would only add noise to its own errors.
    std::vector<Diagnostic> errors;
    if (tree.isText && tree.ok()) errors = applyOverrides(tree, overrides);
    LoadResult result = buildScene(tree);
    if (!errors.empty()) {
        result.scene.reset();
        result.diagnostics.insert(result.diagnostics.end(), errors.begin(), errors.end());
    }
    if (edited) *edited = std::move(tree);
    return result;
}

}  // namespace

LoadResult parseSceneText(std::string_view text, const std::string& filename, const std::vector<Override>& overrides,
                          SyntaxTree* edited) {
    return buildWithOverrides(parseSyntax(text, filename), overrides, edited);
}

LoadResult loadSceneFile(const std::string& path, const std::vector<Override>& overrides, SyntaxTree* edited) {
    std::string bytes, error;
    if (!readSceneFile(path, bytes, error)) {
        LoadResult r;
        r.diagnostics.push_back({Diagnostic::Severity::Error, FileLoc{}, error});
        return r;
    }
    SyntaxTree tree = parseSyntax(bytes, path);
    tree.directory = sceneDirectory(path);
    return buildWithOverrides(std::move(tree), overrides, edited);
}

}  // namespace caustica
