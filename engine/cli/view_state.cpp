#include "view_state.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include <caustica/dsl/format.hpp>
#include <caustica/dsl/parser.hpp>

namespace caustica::view {

namespace {

constexpr double kMaxPitch = 1.55;  // just short of straight up or down

struct Basis {
    glm::dvec3 right, up, forward;
};

// The camera frame as the packer computes it (pack.cpp, makeFrameParams).
Basis basisOf(const Camera& cam) {
    Basis b;
    b.forward = glm::normalize(cam.target - cam.eye);
    b.right = glm::normalize(glm::cross(b.forward, cam.up));
    b.up = glm::cross(b.right, b.forward);
    return b;
}

bool finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

void require(bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument(what);
}

void checkMaterial(const Material& m) {
    require(std::isfinite(m.ior) && m.ior > 0.0, "ior must be > 0");
    require(finite(m.absorption) && glm::all(glm::greaterThanEqual(m.absorption, glm::dvec3(0.0))),
            "absorption must be >= 0");
    require(std::isfinite(m.roughness) && m.roughness > 0.0 && m.roughness <= 1.0, "roughness must be in (0, 1]");
    require(finite(m.albedo) && glm::all(glm::greaterThanEqual(m.albedo, glm::dvec3(0.0))) &&
                glm::all(glm::lessThanEqual(m.albedo, glm::dvec3(1.0))),
            "albedo must be in [0, 1]");
    require(std::isfinite(m.schlick) && m.schlick >= 0.0 && m.schlick <= 1.0, "schlick must be in [0, 1]");
    require(m.coat == 0.0 || (std::isfinite(m.coat) && m.coat > 1.0 && m.coat <= 3.0), "coat must be in (1, 3] or 0");
    require(!m.subsurface || m.coat != 0.0, "subsurface needs a coat");
    require(!m.transparent || (m.coat == 0.0 && !m.subsurface), "a transparent material has no coat");
    require(finite(m.metal) && glm::all(glm::greaterThanEqual(m.metal, glm::dvec3(0.0))) &&
                glm::all(glm::lessThanEqual(m.metal, glm::dvec3(1.0))),
            "metal must be in [0, 1]");
    require(m.metal == glm::dvec3(0.0) || (!m.transparent && m.coat == 0.0),
            "a metal is opaque and has no coat");
    require(finite(m.scattering) && glm::all(glm::greaterThanEqual(m.scattering, glm::dvec3(0.0))),
            "scattering must be >= 0");
    require(finite(m.emission) && glm::all(glm::greaterThanEqual(m.emission, glm::dvec3(0.0))), "emission must be >= 0");
    require(std::isfinite(m.phase) && m.phase > -1.0 && m.phase < 1.0, "phase must be in (-1, 1)");
    require(m.transparent || (m.scattering == glm::dvec3(0.0) && m.emission == glm::dvec3(0.0)),
            "an opaque material has no medium");
    require(m.transparent || !m.transfer.given(), "an opaque material has no transfer function");
    for (int k = 0; k < kTransferKeys; ++k) {
        const auto& points = m.transfer.keys[std::size_t(k)];
        for (std::size_t i = 0; i < points.size(); ++i) {
            require(std::isfinite(points[i].at) && (i == 0 || points[i].at > points[i - 1].at),
                    "transfer points must be in increasing 'at'");
            if (TransferKey(k) == TransferKey::Ior)
                require(std::isfinite(points[i].value.x) && points[i].value.x > 0.0, "transfer ior must be > 0");
            else
                require(finite(points[i].value) && glm::all(glm::greaterThanEqual(points[i].value, glm::dvec3(0.0))),
                        "transfer values must be >= 0");
        }
    }
}


Shape* findShapeIn(Node& node, int& remaining) {
    if (node.op == NodeOp::Shape) return remaining-- == 0 ? &node.shape : nullptr;
    for (Node& child : node.children)
        if (Shape* s = findShapeIn(child, remaining)) return s;
    return nullptr;
}

// The half-space n.x <= d as a quadric: F(x) = d - n.x, inside where F > 0.
Node halfSpace(const glm::dvec3& n, double d) {
    Node node;
    node.op = NodeOp::Shape;
    node.shape.kind = ShapeKind::Plane;
    glm::dmat4 m(0.0);
    for (int i = 0; i < 3; ++i) {
        m[i][3] = -0.5 * n[i];
        m[3][i] = -0.5 * n[i];
    }
    m[3][3] = d;
    node.shape.q.m = m;
    node.shape.bounded = false;
    return node;
}

// ---- writing edited values into a syntax tree ----------------------------------------------------

SyntaxValue numberValue(double v) { return {false, v, formatNumber(v), {}}; }

// Replaces the values of `block`'s parameter `key` (its first occurrence), or adds it.
void setParameter(SyntaxItem& block, const std::string& key, std::vector<SyntaxValue> values) {
    for (SyntaxItem& c : block.children) {
        if (c.keyword != key) continue;
        c.args = std::move(values);
        return;
    }
    SyntaxItem item;
    item.keyword = key;
    item.args = std::move(values);
    block.children.push_back(std::move(item));
}
void setNumber(SyntaxItem& block, const std::string& key, double v) { setParameter(block, key, {numberValue(v)}); }
void setVector(SyntaxItem& block, const std::string& key, const glm::dvec3& v) {
    setParameter(block, key, {numberValue(v.x), numberValue(v.y), numberValue(v.z)});
}

// The first top-level statement `keyword`, added when there is none.
SyntaxItem& statement(SyntaxTree& tree, const std::string& keyword) {
    for (SyntaxItem& item : tree.items)
        if (item.keyword == keyword) return item;
    SyntaxItem item;
    item.keyword = keyword;
    item.hasBlock = true;
    tree.items.push_back(std::move(item));
    return tree.items.back();
}

std::vector<SyntaxItem*> statements(SyntaxTree& tree, const std::string& keyword) {
    std::vector<SyntaxItem*> out;
    for (SyntaxItem& item : tree.items)
        if (item.keyword == keyword) out.push_back(&item);
    return out;
}

bool isShape(const std::string& k) {
    return k == "sphere" || k == "ellipsoid" || k == "cylinder" || k == "cone" || k == "paraboloid" || k == "plane" ||
           k == "quadric";
}
bool isTree(const std::string& k) { return k == "union" || k == "intersect" || k == "subtract"; }

// Shape items in depth-first order, the order of findShape.
void collectShapes(SyntaxItem& item, std::vector<SyntaxItem*>& out) {
    if (isShape(item.keyword)) {
        out.push_back(&item);
        return;
    }
    for (SyntaxItem& c : item.children)
        if (isShape(c.keyword) || isTree(c.keyword)) collectShapes(c, out);
}

bool sameTransfer(const TransferFunction& a, const TransferFunction& b) {
    for (int k = 0; k < kTransferKeys; ++k) {
        const auto &pa = a.keys[std::size_t(k)], &pb = b.keys[std::size_t(k)];
        if (pa.size() != pb.size()) return false;
        for (std::size_t i = 0; i < pa.size(); ++i)
            if (pa[i].at != pb[i].at || pa[i].value != pb[i].value) return false;
    }
    return true;
}

// The `transfer { ... }` block of `t`: one `at` per distinct place, each with the keys it names.
void setTransfer(SyntaxItem& material, const TransferFunction& t) {
    std::vector<double> places;
    for (auto& points : t.keys)
        for (auto& p : points) places.push_back(p.at);
    std::sort(places.begin(), places.end());
    places.erase(std::unique(places.begin(), places.end()), places.end());
    SyntaxItem block;
    block.keyword = "transfer";
    block.hasBlock = true;
    for (double at : places) {
        SyntaxItem point;
        point.keyword = "at";
        point.args = {numberValue(at)};
        block.children.push_back(point);
        for (int k = 0; k < kTransferKeys; ++k)
            for (auto& p : t.keys[std::size_t(k)]) {
                if (p.at != at) continue;
                SyntaxItem value;
                value.keyword = transferKeyName(TransferKey(k));
                value.args = {numberValue(p.value.x)};
                if (TransferKey(k) != TransferKey::Ior)
                    value.args = {numberValue(p.value.x), numberValue(p.value.y), numberValue(p.value.z)};
                block.children.push_back(value);
            }
    }
    for (SyntaxItem& c : material.children)
        if (c.keyword == "transfer") {
            c.children = std::move(block.children);
            return;
        }
    material.children.push_back(std::move(block));
}

// Writes what differs between `edited` and `file` (the scene `tree` gives) into `tree`.
void writeEdits(SyntaxTree& tree, const Scene& file, const Scene& edited) {
    const RenderSettings &r = edited.render, &f = file.render;
    if (r.slices != f.slices) setNumber(statement(tree, "render"), "slices", r.slices);
    if (r.filter != f.filter) setNumber(statement(tree, "render"), "filter", r.filter);
    if (r.lightScale != f.lightScale) setNumber(statement(tree, "render"), "light_scale", r.lightScale);
    if (r.autoQuality != f.autoQuality)
        setParameter(statement(tree, "render"), "quality", {{true, 0.0, r.autoQuality ? "auto" : "fixed", {}}});
    if (r.targetError != f.targetError && r.targetError > 0.0) setNumber(statement(tree, "render"), "error", r.targetError);

    const Camera &c = edited.camera, &fc = file.camera;
    if (c.eye != fc.eye || c.target != fc.target || c.up != fc.up || c.fov != fc.fov) {
        SyntaxItem& cam = statement(tree, "camera");
        setVector(cam, "eye", c.eye);
        setVector(cam, "target", c.target);
        setVector(cam, "up", c.up);
        setNumber(cam, "fov", c.fov);
    }

    std::vector<SyntaxItem*> lights = statements(tree, "light");
    for (std::size_t i = 0; i < edited.lights.size() && i < lights.size(); ++i) {
        const Light &l = edited.lights[i], &fl = file.lights[i];
        if (l.direction != fl.direction) setVector(*lights[i], "direction", l.direction);
        if (l.irradiance != fl.irradiance) setVector(*lights[i], "irradiance", l.irradiance);
        if (l.frame != fl.frame)
            setParameter(*lights[i], "frame", {{true, 0.0, l.frame == LightFrame::Camera ? "camera" : "world", {}}});
    }

    std::vector<SyntaxItem*> materials = statements(tree, "material");
    for (std::size_t i = 0; i < edited.materials.size() && i < materials.size(); ++i) {
        const Material &m = edited.materials[i], &fm = file.materials[i];
        SyntaxItem& item = *materials[i];
        if (m.transparent) {
            if (m.ior != fm.ior) setNumber(item, "ior", m.ior);
            if (m.absorption != fm.absorption) setVector(item, "absorption", m.absorption);
            if (m.scattering != fm.scattering) setVector(item, "scattering", m.scattering);
            if (m.phase != fm.phase) setNumber(item, "phase", m.phase);
            if (m.emission != fm.emission) setVector(item, "emission", m.emission);
            if (!sameTransfer(m.transfer, fm.transfer)) setTransfer(item, m.transfer);
        } else {
            if (m.albedo != fm.albedo) setVector(item, "albedo", m.albedo);
            if (m.schlick != fm.schlick) setNumber(item, "schlick", m.schlick);
            if (m.coat != fm.coat) setNumber(item, "coat", m.coat);
            if (m.subsurface != fm.subsurface) setNumber(item, "subsurface", m.subsurface ? 1.0 : 0.0);
            if (m.metal != fm.metal) setVector(item, "metal", m.metal);
        }
        if (m.roughness != fm.roughness) setNumber(item, "roughness", m.roughness);
    }

    std::vector<SyntaxItem*> objects = statements(tree, "object");
    for (std::size_t i = 0; i < edited.objects.size() && i < objects.size(); ++i) {
        std::vector<SyntaxItem*> shapes;
        for (SyntaxItem& child : objects[i]->children)
            if (isShape(child.keyword) || isTree(child.keyword)) {
                collectShapes(child, shapes);
                break;
            }
        Node& editedRoot = const_cast<Node&>(edited.objects[i].root);
        Node& fileRoot = const_cast<Node&>(file.objects[i].root);
        for (std::size_t s = 0; s < shapes.size(); ++s) {
            const Shape* e = findShape(editedRoot, int(s));
            const Shape* o = findShape(fileRoot, int(s));
            if (!e || !o) break;
            std::vector<SyntaxItem*> perturbs;
            for (SyntaxItem& child : shapes[s]->children)
                if (child.keyword == "perturb") perturbs.push_back(&child);
            for (std::size_t k = 0; k < e->perturbations.size() && k < perturbs.size(); ++k)
                if (e->perturbations[k].factor != o->perturbations[k].factor)
                    perturbs[k]->args = {numberValue(e->perturbations[k].factor)};
        }
    }
}

}  // namespace

OrbitCamera OrbitCamera::fromCamera(const Camera& camera) {
    OrbitCamera o;
    o.target = camera.target;
    const glm::dvec3 offset = camera.eye - camera.target;
    o.distance = std::max(1e-3, glm::length(offset));
    o.pitch = std::clamp(std::asin(std::clamp(offset.y / o.distance, -1.0, 1.0)), -kMaxPitch, kMaxPitch);
    o.yaw = std::atan2(offset.x, offset.z);
    o.fov = camera.fov;
    return o;
}

glm::dvec3 OrbitCamera::eye() const {
    const double c = std::cos(pitch);
    return target + distance * glm::dvec3(c * std::sin(yaw), std::sin(pitch), c * std::cos(yaw));
}

Camera OrbitCamera::camera() const {
    Camera c;
    c.eye = eye();
    c.target = target;
    c.up = {0.0, 1.0, 0.0};
    c.fov = fov;
    return c;
}

std::string describe(const Edit& edit) {
    struct Visitor {
        std::string operator()(const SetMaterial& e) const { return fmt::format("material {}", e.index); }
        std::string operator()(const SetPerturbation& e) const {
            return fmt::format("perturbation {} of object {}", e.perturbation, e.object);
        }
        std::string operator()(const SetSlices& e) const { return fmt::format("slices {}", e.slices); }
        std::string operator()(const SetFilter& e) const { return fmt::format("filter {}", e.filter); }
        std::string operator()(const SetLightScale& e) const { return fmt::format("light scale {}", e.lightScale); }
        std::string operator()(const SetQuality& e) const {
            return e.autoQuality ? fmt::format("quality auto, error {}", e.targetError) : std::string("quality fixed");
        }
        std::string operator()(const SetResolutionScale& e) const { return fmt::format("resolution {}", e.scale); }
        std::string operator()(const SetLight& e) const { return fmt::format("light {}", e.index); }
        std::string operator()(const SetClip&) const { return "clipping plane"; }
        std::string operator()(const Orbit&) const { return "orbit"; }
        std::string operator()(const Pan&) const { return "pan"; }
        std::string operator()(const Zoom&) const { return "zoom"; }
        std::string operator()(const ResetCamera&) const { return "reset camera"; }
        std::string operator()(const SetViewSettings&) const { return "view settings"; }
    };
    return std::visit(Visitor{}, edit);
}

Shape* findShape(Node& root, int shape) {
    if (shape < 0) return nullptr;
    int remaining = shape;
    return findShapeIn(root, remaining);
}

int countShapes(const Node& root) {
    if (root.op == NodeOp::Shape) return 1;
    int n = 0;
    for (const Node& c : root.children) n += countShapes(c);
    return n;
}

ViewState::ViewState(Scene scene) { setScene(std::move(scene), true); }

void ViewState::setScene(Scene scene, bool resetCamera) {
    fileCamera_ = OrbitCamera::fromCamera(scene.camera);
    if (resetCamera || !cameraMoved_) {
        camera_ = fileCamera_;
        cameraMoved_ = false;
    }
    scene_ = std::move(scene);
    ++revision_;
}

// Applies one edit to the state it holds; throws std::invalid_argument for an edit the scene
// language would reject (apply() then puts the state back).
struct ViewState::Editor {
    ViewState& v;
    Scene& s;
    void operator()(const SetMaterial& e) {
        require(e.index >= 0 && e.index < int(s.materials.size()), "no such material");
        checkMaterial(e.material);
        Material m = e.material;
        m.transparent = s.materials[std::size_t(e.index)].transparent;  // a kind never changes
        m.name = s.materials[std::size_t(e.index)].name;
        m.loc = s.materials[std::size_t(e.index)].loc;
        s.materials[std::size_t(e.index)] = m;
    }
    void operator()(const SetPerturbation& e) {
        require(e.object >= 0 && e.object < int(s.objects.size()), "no such object");
        Shape* shape = findShape(s.objects[std::size_t(e.object)].root, e.shape);
        require(shape != nullptr, "no such shape");
        require(e.perturbation >= 0 && e.perturbation < int(shape->perturbations.size()), "no such perturbation");
        require(std::isfinite(e.factor) && std::abs(e.factor) <= kMaxMagnitude, "factor must be finite");
        Perturbation& p = shape->perturbations[std::size_t(e.perturbation)];
        // A bounded shape's box holds only where no perturbation is positive; a factor that
        // turns positive may grow the shape past it, so the box is dropped (the scene bounds
        // then clip), never enlarged by guesswork.
        if (e.factor > 0.0 && p.factor <= 0.0) shape->bounded = false;
        p.factor = e.factor;
    }
    void operator()(const SetSlices& e) {
        require(e.slices >= 1 && e.slices <= kMaxSlices, fmt::format("slices must be in [1, {}]", kMaxSlices));
        s.render.slices = e.slices;
    }
    void operator()(const SetFilter& e) {
        require(std::isfinite(e.filter) && e.filter >= 0.0 && e.filter <= kMaxFilter,
                fmt::format("filter must be in [0, {}]", kMaxFilter));
        s.render.filter = e.filter;
    }
    void operator()(const SetLightScale& e) {
        require(std::isfinite(e.lightScale) && e.lightScale > 0.0 && e.lightScale <= kMaxLightScale,
                fmt::format("light scale must be in (0, {}]", kMaxLightScale));
        s.render.lightScale = e.lightScale;
    }
    void operator()(const SetQuality& e) {
        require(std::isfinite(e.targetError) && e.targetError >= 0.0 && e.targetError <= kMaxTargetError,
                fmt::format("target error must be in (0, {}], or 0 for the default", kMaxTargetError));
        s.render.autoQuality = e.autoQuality;
        s.render.targetError = e.targetError;
    }
    void operator()(const SetResolutionScale& e) {
        require(std::isfinite(e.scale) && e.scale >= 0.05 && e.scale <= 2.0, "resolution scale must be in [0.05, 2]");
        v.settings_.resolutionScale = e.scale;
    }
    void operator()(const SetLight& e) {
        require(e.index >= 0 && e.index < int(s.lights.size()), "no such light");
        require(finite(e.direction) && glm::length(e.direction) > 1e-9, "light direction must be non-zero");
        require(finite(e.irradiance) && glm::all(glm::greaterThanEqual(e.irradiance, glm::dvec3(0.0))),
                "irradiance must be >= 0");
        Light& l = s.lights[std::size_t(e.index)];
        glm::dvec3 d = glm::normalize(e.direction);
        if (e.frame != l.frame) {
            // Keep the direction the light has on screen now: convert it to the new frame.
            const Basis b = basisOf(v.camera_.camera());
            if (e.frame == LightFrame::World)
                d = glm::normalize(b.right * d.x + b.up * d.y + b.forward * d.z);
            else
                d = glm::normalize(glm::dvec3(glm::dot(d, b.right), glm::dot(d, b.up), glm::dot(d, b.forward)));
        }
        l.direction = d;
        l.irradiance = e.irradiance;
        l.frame = e.frame;
    }
    void operator()(const SetClip& e) {
        require(finite(e.clip.normal) && glm::length(e.clip.normal) > 1e-9, "clip normal must be non-zero");
        require(std::isfinite(e.clip.offset), "clip offset must be finite");
        v.clip_ = e.clip;
        v.clip_.normal = glm::normalize(e.clip.normal);
    }
    void operator()(const Orbit& e) {
        v.camera_.yaw = std::remainder(v.camera_.yaw + e.dYaw, 2.0 * M_PI);
        v.camera_.pitch = std::clamp(v.camera_.pitch + e.dPitch, -kMaxPitch, kMaxPitch);
        v.cameraMoved_ = true;
    }
    void operator()(const Pan& e) {
        const Basis b = basisOf(v.camera_.camera());
        const double extent = 2.0 * v.camera_.distance * std::tan(glm::radians(v.camera_.fov) * 0.5);
        v.camera_.target += (-e.dx * b.right + e.dy * b.up) * extent;
        v.cameraMoved_ = true;
    }
    void operator()(const Zoom& e) {
        require(std::isfinite(e.factor) && e.factor > 0.0, "zoom factor must be > 0");
        v.camera_.distance = std::clamp(v.camera_.distance * e.factor, 1e-2, 1e3);
        v.cameraMoved_ = true;
    }
    void operator()(const ResetCamera&) {
        v.camera_ = v.fileCamera_;
        v.cameraMoved_ = false;
    }
    void operator()(const SetViewSettings& e) {
        const ViewSettings& n = e.settings;
        require(n.resolutionScale >= 0.05 && n.resolutionScale <= 2.0, "resolution scale must be in [0.05, 2]");
        require(n.refineLevels >= 0 && n.refineLevels <= 4, "refine levels must be in [0, 4]");
        require(n.movingScale > 0.0 && n.movingScale <= 1.0, "moving scale must be in (0, 1]");
        require(n.targetFps > 0.0 && n.exposure > 0.0, "target fps and exposure must be > 0");
        v.settings_ = n;
    }
};

void ViewState::apply(const Edit& edit) {
    // Edits are checked before anything changes: a throwing visitor leaves a copy behind.
    ViewState before = *this;
    try {
        std::visit(Editor{*this, scene_}, edit);
    } catch (...) {
        *this = std::move(before);
        throw;
    }
    ++revision_;
}

void ViewState::setSource(SyntaxTree source) { source_ = std::make_shared<const SyntaxTree>(std::move(source)); }

Scene ViewState::editedScene() const {
    Scene s = scene_;
    if (cameraMoved_) s.camera = camera_.camera();
    return s;
}

std::string ViewState::sceneText() const {
    if (!source_) throw std::runtime_error("there is no scene file to save the edits into");
    SyntaxTree tree = *source_;
    LoadResult file = buildScene(tree);
    if (!file.ok()) throw std::runtime_error("the scene's source has errors");
    writeEdits(tree, *file.scene, editedScene());
    std::string text = formatSyntax(tree);
    // What is saved must load: check it as the next load will.
    SyntaxTree saved = parseSyntax(text, tree.filename);
    saved.directory = tree.directory;  // the meshes' files, as the next load of the scene file finds them
    LoadResult back = buildScene(saved);
    if (!back.ok()) {
        std::string why;
        for (const Diagnostic& d : back.diagnostics)
            if (d.isError()) why += (why.empty() ? "" : "; ") + d.message;
        throw std::runtime_error("the edited scene would not load: " + why);
    }
    return text;
}

Scene ViewState::frameScene(int width, int height, int slices) const {
    Scene s = scene_;
    s.camera = camera_.camera();
    s.render.width = std::clamp(width, 1, kMaxImageSize);
    s.render.height = std::clamp(height, 1, kMaxImageSize);
    s.render.slices = std::clamp(slices, 1, kMaxSlices);
    if (clip_.enabled) {
        for (Object& o : s.objects) {
            if (clip_.transparentOnly && (o.material < 0 || !s.materials[std::size_t(o.material)].transparent)) continue;
            Node cut;
            cut.op = NodeOp::Intersect;
            cut.loc = o.root.loc;
            cut.children.push_back(std::move(o.root));
            cut.children.push_back(halfSpace(clip_.normal, clip_.offset));
            o.root = std::move(cut);
        }
    }
    return s;
}

}  // namespace caustica::view
