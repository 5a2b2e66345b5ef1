#include "caustica/dsl/format.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>

#include "caustica/dsl/parser.hpp"

namespace caustica {

std::string formatNumber(double value) {
    if (value == 0.0) return std::signbit(value) ? "-0" : "0";
    return fmt::format("{}", value);  // shortest spelling that reads back exactly
}

namespace {

// Canonical order of the parameters in each kind of block; anything else keeps its written order
// after them (shapes, trees and perturbations), then come the transforms in their written order.
const std::map<std::string, std::vector<std::string>>& parameterOrder() {
    static const std::map<std::string, std::vector<std::string>> order = {
        {"render", {"width", "height", "slices", "filter", "light_scale", "max_gain", "gather", "deposits", "quality",
                    "error", "budget"}},
        {"camera", {"eye", "target", "up", "fov"}},
        {"light", {"direction", "irradiance", "frame"}},
        {"environment", {"radiance"}},
        {"bounds", {"min", "max"}},
        {"material", {"ior", "absorption", "roughness", "albedo", "schlick", "coat", "subsurface", "metal", "scattering", "phase",
                      "emission", "transfer"}},
        {"object", {"material"}},
        {"mesh", {"file", "material"}},
        {"sphere", {"center", "radius"}},
        {"ellipsoid", {"center", "radii"}},
        {"cylinder", {"center", "axis", "radius"}},
        {"cone", {"apex", "axis", "angle"}},
        {"paraboloid", {"vertex", "axis", "focal"}},
        {"plane", {"point", "normal"}},
        {"quadric", {"xx", "yy", "zz", "xy", "yz", "xz", "x", "y", "z", "c"}},
    };
    return order;
}

// An item that would take the next token if one followed it: a keyword that takes a name given
// none, or a `perturb` without its shape. The parser only leaves one at the end of a block, and it
// must stay there, or formatting it again would read the following word as its name or shape.
bool isOpenEnded(const SyntaxItem& item) {
    bool takesName = item.keyword == "object" || item.keyword == "mesh" || item.keyword == "material" ||
                     item.keyword == "frame" || item.keyword == "quality";
    if (takesName && item.args.empty() && !item.hasBlock) return true;
    return item.keyword == "perturb" && item.nested.empty();
}

constexpr int kLast = 1 << 20;

int rank(const std::string& block, const SyntaxItem& item) {
    const std::string& keyword = item.keyword;
    if (isOpenEnded(item)) return kLast;
    if (keyword == "translate" || keyword == "rotate" || keyword == "scale") return 2000;
    auto& order = parameterOrder();
    if (auto it = order.find(block); it != order.end()) {
        auto& names = it->second;
        auto at = std::find(names.begin(), names.end(), keyword);
        if (at != names.end()) return static_cast<int>(at - names.begin());
    }
    return 1000;
}

int topRank(const std::string& keyword) {
    if (keyword == "mesh") return topRank("object");  // objects and meshes keep their written order
    static const std::vector<std::string> order = {"render", "camera", "light", "environment", "bounds", "material", "object"};
    auto at = std::find(order.begin(), order.end(), keyword);
    return static_cast<int>(at - order.begin());
}

int topRank(const SyntaxItem& item) {
    if (isOpenEnded(item)) return kLast;
    return topRank(item.keyword);
}

bool multiLine(const SyntaxItem& item) {
    return std::any_of(item.children.begin(), item.children.end(),
                       [](const SyntaxItem& c) { return c.hasBlock || !c.nested.empty(); });
}

void formatItem(const SyntaxItem& item, int indent, std::string& out) {
    out += item.keyword;
    for (auto& a : item.args) {
        out += ' ';
        if (a.isString) out += '"' + a.text + '"';
        else out += a.isWord ? a.text : formatNumber(a.number);
    }
    for (auto& n : item.nested) {
        out += ' ';
        formatItem(n, indent, out);
    }
    if (!item.hasBlock) return;
    std::vector<const SyntaxItem*> children;
    for (auto& c : item.children) children.push_back(&c);
    std::stable_sort(children.begin(), children.end(), [&](const SyntaxItem* a, const SyntaxItem* b) {
        return rank(item.keyword, *a) < rank(item.keyword, *b);
    });
    if (children.empty()) {
        out += " { }";
        return;
    }
    if (!multiLine(item)) {
        out += " {";
        for (auto* c : children) {
            out += ' ';
            formatItem(*c, indent, out);
        }
        out += " }";
        return;
    }
    out += " {\n";
    for (auto* c : children) {
        out.append(static_cast<std::size_t>(indent + 2), ' ');
        formatItem(*c, indent + 2, out);
        out += '\n';
    }
    out.append(static_cast<std::size_t>(indent), ' ');
    out += '}';
}

}  // namespace

std::string formatSyntax(const SyntaxTree& tree) {
    std::vector<const SyntaxItem*> items;
    for (auto& i : tree.items) items.push_back(&i);
    std::stable_sort(items.begin(), items.end(),
                     [](const SyntaxItem* a, const SyntaxItem* b) { return topRank(*a) < topRank(*b); });
    std::string out;
    int previous = -1;
    for (auto* item : items) {
        int r = topRank(*item);
        // A blank line before the materials, and around each object and mesh.
        bool objectLike = r >= topRank("object");
        if (previous >= 0 && ((r != previous && r >= topRank("material")) || objectLike)) out += '\n';
        formatItem(*item, 0, out);
        out += '\n';
        previous = r;
    }
    return out;
}

std::string formatSceneText(std::string_view text, const std::string& filename) {
    SyntaxTree tree = parseSyntax(text, filename);
    tree.directory = sceneDirectory(filename);  // where its meshes' files are (checked with the rest)
    LoadResult result = buildScene(tree);
    if (!result.ok()) throw SceneError(std::move(result.diagnostics));
    return formatSyntax(tree);
}

}  // namespace caustica
