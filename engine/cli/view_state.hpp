// The viewer's model: the scene being shown, the orbit camera, the view settings, and the edits
// the panel (and the tests) make to them. Every change goes through ViewState::apply(Edit), so the
// panel, the mouse and the tests share one code path. No window, no Vulkan.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <glm/glm.hpp>

#include <caustica/dsl/ast.hpp>
#include <caustica/dsl/scene.hpp>

namespace caustica::view {

// A camera orbiting its target: yaw about the scene's up axis (y), pitch above the horizon.
struct OrbitCamera {
    glm::dvec3 target{0.0};
    double distance = 3.0;
    double yaw = 0.0;    // radians; 0 looks along -z (eye on +z)
    double pitch = 0.3;  // radians, within (-pi/2, pi/2)
    double fov = 40.0;

    static OrbitCamera fromCamera(const Camera& camera);
    Camera camera() const;  // up is always +y
    glm::dvec3 eye() const;
};

// A clipping plane that cuts the chosen objects: what lies on the side the normal points to is
// removed (the objects are intersected with the half-space n.x <= offset).
struct ClipPlane {
    bool enabled = false;
    glm::dvec3 normal{1.0, 0.0, 0.0};
    double offset = 0.0;
    bool transparentOnly = true;  // cut only transparent objects (leaves floors and walls whole)
};

// What is interactive and not part of the scene file.
struct ViewSettings {
    double resolutionScale = 0.5;   // render size relative to the window
    bool refine = true;             // refine (more slices) while the view is still
    int refineLevels = 2;           // at most slices x 2^levels when still
    double movingScale = 0.5;       // resolution factor while the camera moves (adapts)
    double targetFps = 8.0;         // the frame rate kept while moving
    double exposure = 1.0;          // display only
};

// The edits. Indices refer to Scene::materials, Scene::objects and Scene::lights.
struct SetMaterial { int index; Material material; };
// The k-th perturbation of the s-th shape (depth-first order) of object `object`.
struct SetPerturbation { int object; int shape; int perturbation; double factor; };
struct SetSlices { int slices; };
struct SetFilter { double filter; };
struct SetLightScale { double lightScale; };
// quality auto (slices, light grid and filter chosen, docs/quality.md) and its target error (0: the default).
struct SetQuality { bool autoQuality; double targetError; };
struct SetResolutionScale { double scale; };
// direction: the direction the light travels, in its frame; `frame` switches between a light fixed
// to the world and one fixed to the camera (its direction is converted so that it does not jump).
struct SetLight { int index; glm::dvec3 direction; glm::dvec3 irradiance; LightFrame frame; };
struct SetClip { ClipPlane clip; };
struct Orbit { double dYaw; double dPitch; };     // radians
struct Pan { double dx; double dy; };             // fractions of the view height
struct Zoom { double factor; };                   // distance *= factor
struct ResetCamera {};
struct SetViewSettings { ViewSettings settings; };

using Edit = std::variant<SetMaterial, SetPerturbation, SetSlices, SetFilter, SetLightScale, SetQuality,
                          SetResolutionScale, SetLight, SetClip, Orbit, Pan, Zoom, ResetCamera, SetViewSettings>;

// A human-readable name of an edit, for the status line ("material glass").
std::string describe(const Edit& edit);

// Finds shape `shape` (depth-first) of a node tree; nullptr when there are fewer.
Shape* findShape(Node& root, int shape);
int countShapes(const Node& root);

class ViewState {
public:
    ViewState() = default;
    explicit ViewState(Scene scene);

    // Replaces the scene (a reload of the file). The camera is kept when the user has moved it,
    // unless `resetCamera`; the file's render settings (slices, filter, light scale) replace the
    // current ones.
    void setScene(Scene scene, bool resetCamera = false);

    // The syntax tree the scene was built from (the file with its --set overrides); what
    // sceneText() writes the edits into. Without one, the scene cannot be saved.
    void setSource(SyntaxTree source);
    bool hasSource() const noexcept { return source_ != nullptr; }

    // Applies one edit; throws std::invalid_argument for an index out of range or a value the
    // scene language would reject (ior <= 0, negative absorption, ...); the state is unchanged then.
    void apply(const Edit& edit);

    const Scene& scene() const noexcept { return scene_; }  // as edited, without camera and clip
    const OrbitCamera& camera() const noexcept { return camera_; }
    const ClipPlane& clip() const noexcept { return clip_; }
    const ViewSettings& settings() const noexcept { return settings_; }
    bool cameraMoved() const noexcept { return cameraMoved_; }
    // Bumped by every edit that changes the picture (the camera included).
    std::uint64_t revision() const noexcept { return revision_; }

    // The edited scene as a file would give it: scene() with the orbit camera once it was moved
    // (up +y); without the clipping plane and the view settings, which are not part of a scene.
    Scene editedScene() const;
    // editedScene() as scene text in `caustica format`'s canonical form: the source with every
    // edited value written into it (nothing else changes). Throws std::runtime_error when there is
    // no source or the text would not load back (e.g. the camera was turned until a world light
    // travels towards it), with the reason.
    std::string sceneText() const;

    // The scene to render at `width` x `height` with `slices` planes: the edited scene with the
    // orbit camera and the clipping plane applied.
    Scene frameScene(int width, int height, int slices) const;

private:
    struct Editor;  // the visitor apply() sends an edit to

    Scene scene_;
    std::shared_ptr<const SyntaxTree> source_;  // shared: every edit copies the state
    OrbitCamera camera_;
    OrbitCamera fileCamera_;
    ClipPlane clip_;
    ViewSettings settings_;
    bool cameraMoved_ = false;
    std::uint64_t revision_ = 0;
};

}  // namespace caustica::view
