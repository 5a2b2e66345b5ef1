// `caustica view SCENE`: an interactive window. The plane sweep renders every frame (Renderer,
// read back to the host); the tone-mapped pixels are copied into the swapchain image and a Dear
// ImGui panel is drawn over them. Every change (panel, mouse, keys) goes through
// ViewSession::apply, the path the tests drive without a window. See docs/viewer.md.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_vulkan.h>

#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/scene.hpp>
#include <caustica/image.hpp>
#include <caustica/renderer.hpp>
#include <caustica/vk/context.hpp>

#include "command.hpp"
#include "command_common.hpp"
#include "view_session.hpp"
#include "view_window.hpp"

namespace caustica::cli {

namespace {

using namespace caustica::view;

constexpr const char* kKeys =
    "Mouse: left drag orbits, right or middle drag (or shift + left) pans, wheel zooms.\n"
    "Keys (when the panel does not have the keyboard):\n"
    "  S      screenshot of the render to PNG (8-bit sRGB)\n"
    "  E      screenshot of the render to EXR (linear floats)\n"
    "  W      screenshot of the whole window, panel included, to PNG\n"
    "  Ctrl+S save the edited scene (canonical form) to NAME-edited.scene beside the opened one\n"
    "         (then NAME-edited-2.scene, ...), or to the path typed in the panel; never overwrites a file\n"
    "  R      reset the camera to the scene file's\n"
    "  Tab    show or hide the panel (F1 too)\n"
    "  Esc, Q quit\n"
    "The scene file is watched: saving it reloads it; a parse error is shown and the last good scene stays.";

struct ViewCliOptions {
    std::string scene;
    int width = 960, height = 640;
    std::optional<double> scale;
    std::optional<int> slices;
    std::vector<std::string> sets;
    int frames = 0;
    std::string screenshot;
    std::string windowScreenshot;
    std::string shotDir = ".";
    bool noRefine = false;
    bool noPanel = false;
    std::string device;
    bool validate = false;
};

// Input gathered by GLFW callbacks (chained by the ImGui backend, which is installed after them).
struct KeyPress {
    int key;
    int mods;  // GLFW_MOD_CONTROL, ...
};
struct Input {
    double scroll = 0.0;
    std::vector<KeyPress> keys;  // pressed this frame
};

// The panel's "Scene" section: where to save, and whether its button was pressed.
struct SaveBox {
    std::array<char, 1024> path{};  // empty: NAME-edited.scene beside the opened scene
    bool requested = false;
};

// The panel is a column at the window's left, the render beside it; its width is the user's.
constexpr float kPanelWidth = 340.0f;
float minPanelWidth(std::uint32_t windowWidth) { return std::min(180.0f, float(windowWidth) * 0.5f); }
float maxPanelWidth(std::uint32_t windowWidth) {
    return std::max(minPanelWidth(windowWidth), float(windowWidth) - 32.0f);
}

// sRGB encoding of [0, 1] through a table (the display path runs per window pixel).
class SrgbTable {
public:
    SrgbTable() {
        for (std::size_t i = 0; i < table_.size(); ++i) {
            const double x = double(i) / double(table_.size() - 1);
            const double e = x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
            table_[i] = std::uint8_t(std::lround(std::clamp(e, 0.0, 1.0) * 255.0));
        }
    }
    std::uint8_t operator()(float linear) const {
        if (!(linear > 0.0f)) return 0;  // NaN too
        if (linear >= 1.0f) return 255;
        return table_[std::size_t(linear * float(table_.size() - 1) + 0.5f)];
    }

private:
    std::array<std::uint8_t, 4096> table_{};
};

double srgbDecode(double e) { return e <= 0.04045 ? e / 12.92 : std::pow((e + 0.055) / 1.055, 2.4); }

// The render, scaled (nearest) to the window's columns from `left` on and tone-mapped (exposure,
// clamp, sRGB); the columns left of it, under the panel, are dark grey.
void displayPixels(const ImageRGBA& image, std::uint32_t width, std::uint32_t height, std::uint32_t left, bool bgra,
                   double exposure, const glm::dvec3& background, std::vector<std::uint8_t>& out) {
    static const SrgbTable srgb;
    out.assign(std::size_t(width) * height * 4, 255);
    const float e = float(exposure);
    left = std::min(left, width > 0 ? width - 1 : 0);
    const std::uint32_t area = width - left;
    for (std::uint32_t y = 0; y < height; ++y) {
        for (std::uint32_t x = 0; x < width; ++x) {
            std::uint8_t* p = &out[(std::size_t(y) * width + x) * 4];
            if (x < left) {
                p[0] = p[1] = p[2] = 24;
                p[3] = 255;
                continue;
            }
            float rgb[3] = {float(background.x), float(background.y), float(background.z)};
            if (image.width > 0 && image.height > 0) {
                const int sx = std::min(image.width - 1, int(std::uint64_t(x - left) * image.width / area));
                const int sy = std::min(image.height - 1, int(std::uint64_t(y) * image.height / height));
                const float* s = image.at(sx, sy);
                rgb[0] = s[0], rgb[1] = s[1], rgb[2] = s[2];
            }
            p[bgra ? 2 : 0] = srgb(rgb[0] * e);
            p[1] = srgb(rgb[1] * e);
            p[bgra ? 0 : 2] = srgb(rgb[2] * e);
            p[3] = 255;
        }
    }
}

ImageRGBA bytesToImage(const std::vector<std::uint8_t>& bytes, int width, int height) {
    ImageRGBA image(width, height);
    for (std::size_t i = 0; i < bytes.size(); ++i)
        image.pixels[i] = (i % 4 == 3) ? bytes[i] / 255.0f : float(srgbDecode(bytes[i] / 255.0));
    return image;
}

bool dragDouble(const char* label, double& v, double speed, double lo, double hi, const char* format = "%.3f") {
    return ImGui::DragScalar(label, ImGuiDataType_Double, &v, float(speed), &lo, &hi, format,
                             ImGuiSliderFlags_AlwaysClamp);
}
bool dragDouble3(const char* label, glm::dvec3& v, double speed, double lo, double hi, const char* format = "%.3f") {
    return ImGui::DragScalarN(label, ImGuiDataType_Double, &v.x, 3, float(speed), &lo, &hi, format,
                              ImGuiSliderFlags_AlwaysClamp);
}
bool color3(const char* label, glm::dvec3& v) {
    float c[3] = {float(v.x), float(v.y), float(v.z)};
    if (!ImGui::ColorEdit3(label, c, ImGuiColorEditFlags_Float)) return false;
    v = glm::dvec3(c[0], c[1], c[2]);
    return true;
}

// The panel's sections: each reads the state and adds the edits it asks for.

void statusSection(const ViewSession& session, const vk::Context& context, std::uint32_t windowWidth,
                   std::uint32_t windowHeight) {
    const RenderResult& r = session.lastResult();
    ImGui::Text("%s", context.deviceInfo().name.c_str());
    ImGui::Text("window %ux%u, render %dx%d", windowWidth, windowHeight, r.image.width, r.image.height);
    if (r.gpuTimeAvailable()) ImGui::Text("frame: %.1f ms GPU, %.1f ms wall", r.gpuMs, r.wallMs);
    else ImGui::Text("frame: %.1f ms wall (no GPU timestamps)", r.wallMs);
    for (const PassTime& section : r.sections)  // the sweep's named sections (RenderResult::sections)
        if (section.ms >= 0.0 && section.dispatches > 0)
            ImGui::Text("  %s: %.1f ms, %llu dispatch%s", section.name.c_str(), section.ms,
                        static_cast<unsigned long long>(section.dispatches), section.dispatches == 1 ? "" : "es");
    ImGui::TextWrapped("%s", session.quality().status.c_str());
    if (!session.renderError().empty())
        ImGui::TextColored(ImVec4(1, 0.4f, 0.3f, 1), "%s", session.renderError().c_str());
}

void renderSection(const ViewState& state, std::vector<Edit>& edits) {
    if (!ImGui::CollapsingHeader("Render", ImGuiTreeNodeFlags_DefaultOpen)) return;
    const Scene& scene = state.scene();
    int slices = scene.render.slices;
    if (ImGui::SliderInt("slices", &slices, 4, 1024, "%d", ImGuiSliderFlags_Logarithmic))
        edits.push_back(SetSlices{std::max(1, slices)});
    ViewSettings vs = state.settings();
    bool changed = false;
    changed |= dragDouble("resolution", vs.resolutionScale, 0.005, 0.05, 2.0, "x%.2f");
    changed |= ImGui::Checkbox("refine when still", &vs.refine);
    ImGui::SameLine();
    ImGui::SetNextItemWidth(80);
    changed |= ImGui::SliderInt("levels", &vs.refineLevels, 0, 4);
    changed |= dragDouble("moving fps", vs.targetFps, 0.1, 0.5, 120.0, "%.1f");
    changed |= dragDouble("exposure", vs.exposure, 0.01, 0.01, 100.0, "%.2f");
    if (changed) edits.push_back(SetViewSettings{vs});
    double filter = scene.render.filter;
    if (dragDouble("filter width", filter, 0.01, 0.0, kMaxFilter, "%.2f")) edits.push_back(SetFilter{filter});
    double lightScale = scene.render.lightScale;
    if (dragDouble("light scale", lightScale, 0.005, 0.05, kMaxLightScale, "%.2f"))
        edits.push_back(SetLightScale{lightScale});
    // quality auto: slices, filter and light scale above are then chosen (docs/quality.md).
    bool autoQuality = scene.render.autoQuality;
    double targetError = scene.render.targetError > 0.0 ? scene.render.targetError : kDefaultTargetError;
    bool qualityChanged = ImGui::Checkbox("quality auto", &autoQuality);
    ImGui::SameLine();
    ImGui::SetNextItemWidth(80);
    qualityChanged |= dragDouble("target error", targetError, 0.0005, 0.001, kMaxTargetError, "%.3f");
    if (qualityChanged) edits.push_back(SetQuality{autoQuality, targetError});
}

void lightSection(const Scene& scene, std::vector<Edit>& edits) {
    if (!ImGui::CollapsingHeader("Light", ImGuiTreeNodeFlags_DefaultOpen)) return;
    for (std::size_t i = 0; i < scene.lights.size(); ++i) {
        ImGui::PushID(int(i));
        const Light& l = scene.lights[i];
        glm::dvec3 d = l.direction, e = l.irradiance;
        int frame = l.frame == LightFrame::Camera ? 0 : 1;
        bool changed = false;
        ImGui::Text("light %zu, fixed to", i);
        ImGui::SameLine();
        changed |= ImGui::RadioButton("camera", &frame, 0);
        ImGui::SameLine();
        changed |= ImGui::RadioButton("world", &frame, 1);
        changed |= dragDouble3("direction", d, 0.005, -1.0, 1.0);
        changed |= dragDouble3("irradiance", e, 0.01, 0.0, 1000.0, "%.2f");
        if (changed && glm::length(d) > 1e-6)
            edits.push_back(SetLight{int(i), d, e, frame == 0 ? LightFrame::Camera : LightFrame::World});
        ImGui::PopID();
    }
}

// The points of a transfer function, per key: each point's place `at` (kept between its
// neighbours', so that they stay in increasing order) and its value.
bool transferEditor(TransferFunction& t) {
    if (!t.given() || !ImGui::TreeNodeEx("transfer", ImGuiTreeNodeFlags_DefaultOpen, "transfer (of F')")) return false;
    bool changed = false;
    for (int k = 0; k < kTransferKeys; ++k) {
        auto& points = t.keys[std::size_t(k)];
        const char* key = transferKeyName(TransferKey(k));
        for (std::size_t i = 0; i < points.size(); ++i) {
            ImGui::PushID(k * 1000 + int(i));
            const double lo = i > 0 ? points[i - 1].at + 1e-4 : -1e3;
            const double hi = i + 1 < points.size() ? points[i + 1].at - 1e-4 : 1e3;
            ImGui::SetNextItemWidth(ImGui::GetFontSize() * 5.0f);
            changed |= dragDouble(fmt::format("{} at##at", key).c_str(), points[i].at, 0.002, lo, hi);
            ImGui::SameLine();
            if (TransferKey(k) == TransferKey::Ior) changed |= dragDouble("##value", points[i].value.x, 0.002, 1.0, 3.0);
            else changed |= dragDouble3("##value", points[i].value, 0.01, 0.0, 100.0, "%.2f");
            ImGui::PopID();
        }
    }
    ImGui::TreePop();
    return changed;
}

void materialSection(const Scene& scene, std::vector<Edit>& edits) {
    if (!ImGui::CollapsingHeader("Materials", ImGuiTreeNodeFlags_DefaultOpen)) return;
    for (std::size_t i = 0; i < scene.materials.size(); ++i) {
        ImGui::PushID(int(100 + i));
        Material m = scene.materials[i];
        if (ImGui::TreeNodeEx(m.name.c_str(), ImGuiTreeNodeFlags_DefaultOpen, "%s (%s)", m.name.c_str(),
                              m.transparent ? "transparent" : "opaque")) {
            bool changed = false;
            if (m.transparent) {
                changed |= dragDouble("ior", m.ior, 0.002, 1.0, 3.0);
                changed |= dragDouble3("absorption", m.absorption, 0.01, 0.0, 100.0, "%.2f");
                changed |= dragDouble3("scattering", m.scattering, 0.01, 0.0, 100.0, "%.2f");
                changed |= dragDouble("phase", m.phase, 0.005, -0.99, 0.99);
                changed |= dragDouble3("emission", m.emission, 0.01, 0.0, 100.0, "%.2f");
                changed |= transferEditor(m.transfer);
            } else if (m.metal != glm::dvec3(0.0)) {  // a mirror: its reflectance only
                changed |= color3("metal", m.metal);
            } else {
                changed |= color3("albedo", m.albedo);
                if (m.coat > 1.0) {  // the coat's highlight replaces Schlick's lobe
                    changed |= dragDouble("coat", m.coat, 0.002, 1.001, 3.0);
                    changed |= ImGui::Checkbox("subsurface", &m.subsurface);
                } else {
                    changed |= dragDouble("schlick", m.schlick, 0.005, 0.0, 1.0);
                }
            }
            if (m.metal == glm::dvec3(0.0)) changed |= dragDouble("roughness", m.roughness, 0.002, 0.001, 1.0);
            if (changed) edits.push_back(SetMaterial{int(i), m});
            ImGui::TreePop();
        }
        ImGui::PopID();
    }
}

// Shown only when some shape has a perturbation.
void perturbationSection(const Scene& scene, std::vector<Edit>& edits) {
    bool anyPerturbation = false;
    for (const Object& o : scene.objects)
        for (int s = 0, n = countShapes(o.root); s < n; ++s)
            anyPerturbation |= !findShape(const_cast<Node&>(o.root), s)->perturbations.empty();
    if (!anyPerturbation || !ImGui::CollapsingHeader("Perturbations", ImGuiTreeNodeFlags_DefaultOpen)) return;
    for (std::size_t oi = 0; oi < scene.objects.size(); ++oi) {
        Node& root = const_cast<Node&>(scene.objects[oi].root);
        for (int s = 0, n = countShapes(root); s < n; ++s) {
            const Shape* shape = findShape(root, s);
            for (std::size_t k = 0; k < shape->perturbations.size(); ++k) {
                double f = shape->perturbations[k].factor;
                const std::string label = fmt::format("{} #{}.{}", scene.objects[oi].name, s, k);
                if (dragDouble(label.c_str(), f, 0.005, -10.0, 10.0))
                    edits.push_back(SetPerturbation{int(oi), s, int(k), f});
            }
        }
    }
}

void clipSection(const ViewState& state, std::vector<Edit>& edits) {
    if (!ImGui::CollapsingHeader("Clipping plane")) return;
    ClipPlane c = state.clip();
    bool changed = ImGui::Checkbox("cut", &c.enabled);
    ImGui::SameLine();
    changed |= ImGui::Checkbox("transparent objects only", &c.transparentOnly);
    changed |= dragDouble3("normal", c.normal, 0.005, -1.0, 1.0);
    changed |= dragDouble("offset", c.offset, 0.005, -100.0, 100.0);
    if (changed && glm::length(c.normal) > 1e-6) edits.push_back(SetClip{c});
}

void sceneSection(const ViewSession& session, SaveBox& save) {
    if (!ImGui::CollapsingHeader("Scene file", ImGuiTreeNodeFlags_DefaultOpen)) return;
    ImGui::TextWrapped("%s", session.path().empty() ? "(no file)" : session.path().c_str());
    ImGui::SetNextItemWidth(-1);
    ImGui::InputTextWithHint("##save-path", "path (empty: NAME-edited.scene)", save.path.data(),
                             save.path.size());
    if (ImGui::Button("save edited scene (Ctrl+S)")) save.requested = true;
}

void cameraSection(const ViewState& state, std::vector<Edit>& edits) {
    if (!ImGui::CollapsingHeader("Camera")) return;
    const OrbitCamera& cam = state.camera();
    const glm::dvec3 eye = cam.eye();
    ImGui::Text("eye %.2f %.2f %.2f", eye.x, eye.y, eye.z);
    ImGui::Text("target %.2f %.2f %.2f", cam.target.x, cam.target.y, cam.target.z);
    if (ImGui::Button("reset camera (R)")) edits.push_back(ResetCamera{});
}

// The panel: reads the session, returns the edits it asks for (applied before the next render).
// It fills the window's height at its left edge; its width (dragged at its right edge) goes to
// `width`, 0 while it is collapsed (its title bar then sits over the image's corner).
std::vector<Edit> buildPanel(const ViewSession& session, const vk::Context& context, std::uint32_t windowWidth,
                             std::uint32_t windowHeight, float& width, SaveBox& save) {
    std::vector<Edit> edits;
    const ViewState& state = session.state();
    const float h = float(windowHeight);
    ImGui::SetNextWindowPos(ImVec2(0, 0), ImGuiCond_Always);
    ImGui::SetNextWindowSize(ImVec2(width, h), ImGuiCond_Once);
    ImGui::SetNextWindowSizeConstraints(ImVec2(minPanelWidth(windowWidth), h), ImVec2(maxPanelWidth(windowWidth), h));
    const bool open = ImGui::Begin("caustica", nullptr, ImGuiWindowFlags_NoMove);
    if (!open) {
        width = 0.0f;
        ImGui::End();
        return edits;
    }
    width = ImGui::GetWindowWidth();
    ImGui::PushItemWidth(-ImGui::GetFontSize() * 7.0f);  // the labels keep their room as the panel narrows
    statusSection(session, context, windowWidth, windowHeight);
    renderSection(state, edits);
    lightSection(state.scene(), edits);
    materialSection(state.scene(), edits);
    perturbationSection(state.scene(), edits);
    clipSection(state, edits);
    cameraSection(state, edits);
    sceneSection(session, save);
    if (ImGui::CollapsingHeader("Keys")) ImGui::TextUnformatted(kKeys);
    ImGui::PopItemWidth();
    ImGui::End();
    return edits;
}

// Parse errors of the watched file, shown even with the panel hidden.
void drawDiagnostics(const ViewSession& session, std::uint32_t windowHeight, std::uint32_t left,
                     const std::string& message) {
    const bool failed = session.parseFailed();
    if (!failed && message.empty()) return;
    ImGui::SetNextWindowPos(ImVec2(float(left) + 8, float(windowHeight) - 8), ImGuiCond_Always, ImVec2(0, 1));
    ImGui::SetNextWindowBgAlpha(0.8f);
    ImGui::Begin("##messages", nullptr,
                 ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoFocusOnAppearing |
                     ImGuiWindowFlags_NoNav);
    if (failed) {
        ImGui::TextColored(ImVec4(1, 0.45f, 0.35f, 1), "%s did not parse; showing the last good scene:",
                           session.path().c_str());
        for (const auto& d : session.diagnostics()) ImGui::TextColored(ImVec4(1, 0.7f, 0.6f, 1), "%s", d.c_str());
    }
    if (!message.empty()) ImGui::TextUnformatted(message.c_str());
    ImGui::End();
}

void saveImage(const std::string& path, const ImageRGBA& image) {
    const std::filesystem::path parent = std::filesystem::path(path).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    writeImage(path, image);
}

// --scale and --no-refine; false, after printing why, when the scale is out of range.
bool applyViewOptions(const ViewCliOptions& options, ViewState& state) {
    ViewSettings vs = state.settings();
    if (options.scale) vs.resolutionScale = *options.scale;
    if (options.noRefine) vs.refine = false;
    try {
        state.apply(SetViewSettings{vs});
    } catch (const std::invalid_argument& e) {
        fmt::print(stderr, "caustica view: error: {}\n", e.what());
        return false;
    }
    return true;
}

std::unique_ptr<Window> openWindow(const ViewCliOptions& options) {
    try {
        return std::make_unique<Window>(options.width, options.height, "caustica view - " + options.scene);
    } catch (const std::exception& e) {
        fmt::print(stderr, "caustica view: error: {}\n", e.what());
        return nullptr;
    }
}

// A context that can present to the window; prints the device. On failure prints why, sets
// `exitCode` and returns null.
std::unique_ptr<vk::Context> openViewContext(const ViewCliOptions& options, int& exitCode) {
    vk::ContextOptions contextOptions;
    contextOptions.validate = options.validate;
    contextOptions.device = options.device;
    Window::prepareContext(contextOptions);
    std::unique_ptr<vk::Context> context;
    try {
        context = std::make_unique<vk::Context>(contextOptions);
    } catch (const vk::DeviceSelectionError& e) {
        fmt::print(stderr, "caustica view: error: {}\n", e.what());
        exitCode = options.device.empty() ? kExitFailure : kExitInvalid;
        return nullptr;
    }
    fmt::print("device: {} ({}){}\n", context->deviceInfo().name, vk::deviceTypeName(context->deviceInfo().type),
               context->validationEnabled() ? ", validation on" : "");
    return context;
}

// The scroll wheel and the keys into `input`, then Dear ImGui (its GLFW backend chains the callbacks).
void startInput(GLFWwindow* win, Input& input) {
    glfwSetWindowUserPointer(win, &input);
    glfwSetScrollCallback(win, [](GLFWwindow* w, double, double dy) {
        static_cast<Input*>(glfwGetWindowUserPointer(w))->scroll += dy;
    });
    glfwSetKeyCallback(win, [](GLFWwindow* w, int key, int, int action, int mods) {
        if (action == GLFW_PRESS) static_cast<Input*>(glfwGetWindowUserPointer(w))->keys.push_back({key, mods});
    });

    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini beside the user's files
    ImGui::StyleColorsDark();
    ImGui_ImplGlfw_InitForVulkan(win, true);  // chains the callbacks above
}

// The window's frames: events, edits, render, panel, present; until the window closes or, with
// --frames, that many frames were shown.
class FrameLoop {
public:
    FrameLoop(const ViewCliOptions& options, const std::string& sceneName, vk::Context& context, GLFWwindow* win,
              Input& input, ViewSession& session, Presenter& presenter)
        : options_(options), context_(context), win_(win), input_(input), session_(session), presenter_(presenter),
          headless_(options.frames > 0), stem_(sceneName.empty() ? std::string("view") : sceneName) {
        glfwGetCursorPos(win_, &lastX_, &lastY_);
        const std::uint32_t w = presenter_.width();
        // At first at most 2/5 of the window, so that a small window keeps most of its width for the image.
        panelWidth_ = std::clamp(std::min(kPanelWidth, 0.4f * float(w)), minPanelWidth(w), maxPanelWidth(w));
    }

    bool headless() const noexcept { return headless_; }

    void run() {
        while (!glfwWindowShouldClose(win_)) {
            if (headless_ && frame_ >= options_.frames) break;
            glfwPollEvents();
            pollFile();
            // The panel's edits of the last frame apply now, with the mouse's and the keys'.
            std::vector<Edit> edits = std::move(panelEdits_);
            panelEdits_.clear();
            const bool moving = mouse(edits);
            keys(edits);
            apply(edits);
            const bool rendered = render(moving);
            drawUi();
            if (!present()) {
                pixels_.clear();  // resized: redo this frame
                continue;
            }
            ++frame_;
            // Nothing left to refine and nobody moving: sleep until an event (or the next poll).
            if (!headless_ && !rendered && !moving) glfwWaitEventsTimeout(0.25);
        }
    }

    // After a headless run: the screenshots and the last frame's numbers; the exit code.
    int finishHeadless() {
        if (!options_.screenshot.empty()) {
            saveImage(options_.screenshot, session_.image());
            fmt::print("wrote {}\n", options_.screenshot);
        }
        if (!options_.windowScreenshot.empty()) fmt::print("wrote {}\n", options_.windowScreenshot);
        const RenderResult& r = session_.lastResult();
        fmt::print("frames: {}, last {}x{}, {} slices, {:.1f} ms wall{}{}\n", frame_, r.image.width, r.image.height,
                   r.planes, r.wallMs, r.gpuTimeAvailable() ? fmt::format(", {:.1f} ms GPU", r.gpuMs) : "",
                   imageLeft() > 0 ? fmt::format(", panel {} px wide beside the image", imageLeft()) : "");
        if (!session_.renderError().empty()) {
            fmt::print(stderr, "caustica view: error: {}\n", session_.renderError());
            return kExitInvalid;
        }
        return kExitOk;
    }

private:
    // Printed, and shown in the window for a few seconds.
    void say(std::string text) {
        fmt::print("{}\n", text);
        std::fflush(stdout);
        message_ = std::move(text);
        messageUntil_ = std::chrono::steady_clock::now() + std::chrono::seconds(4);
    }

    // The window columns the panel takes, left of the image (none while hidden or collapsed).
    std::uint32_t imageLeft() const {
        if (!panel_) return 0;
        return std::min(std::uint32_t(std::lround(panelWidth_)), presenter_.width() > 16 ? presenter_.width() - 16 : 0);
    }

    // The edited scene to the panel's path or the next NAME-edited.scene; says where, or why not.
    void saveScene() {
        try {
            say("saved the edited scene to " + session_.saveScene(std::string(save_.path.data())));
        } catch (const std::exception& e) {
            say(fmt::format("scene not saved: {}", e.what()));
        }
    }

    std::string shotPath(const char* ext) {
        return (std::filesystem::path(options_.shotDir) / fmt::format("{}-{:03}.{}", stem_, shots_++, ext)).string();
    }

    // The watched file, four times a second; and the message's time runs out.
    void pollFile() {
        const auto now = std::chrono::steady_clock::now();
        if (now - lastPoll_ > std::chrono::milliseconds(250)) {
            lastPoll_ = now;
            if (session_.pollFile())
                say(session_.parseFailed() ? fmt::format("{}: parse error, keeping the last good scene", options_.scene)
                                           : fmt::format("reloaded {}", options_.scene));
        }
        if (now > messageUntil_) message_.clear();
    }

    // Orbit, pan, zoom (unless ImGui had the mouse during the last frame). Returns whether the
    // user is moving the view or dragging a control of the panel.
    bool mouse(std::vector<Edit>& edits) {
        const ImGuiIO& io = ImGui::GetIO();
        double x = 0, y = 0;
        glfwGetCursorPos(win_, &x, &y);
        const double dx = x - lastX_, dy = y - lastY_;
        lastX_ = x, lastY_ = y;
        bool moving = ImGui::IsAnyItemActive();  // dragging a control of the panel
        if (!io.WantCaptureMouse) {
            const bool left = glfwGetMouseButton(win_, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
            const bool right = glfwGetMouseButton(win_, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS ||
                               glfwGetMouseButton(win_, GLFW_MOUSE_BUTTON_MIDDLE) == GLFW_PRESS;
            const bool shift = glfwGetKey(win_, GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS ||
                               glfwGetKey(win_, GLFW_KEY_RIGHT_SHIFT) == GLFW_PRESS;
            const double h = std::max(1u, presenter_.height());
            if ((left && !shift) && (dx != 0 || dy != 0)) edits.push_back(Orbit{-dx * 0.01, dy * 0.01});
            if ((right || (left && shift)) && (dx != 0 || dy != 0)) edits.push_back(Pan{dx / h, dy / h});
            if (input_.scroll != 0) edits.push_back(Zoom{std::pow(0.9, input_.scroll)});
            moving |= left || right || input_.scroll != 0;
        }
        input_.scroll = 0;
        return moving;
    }

    // The keys pressed (unless ImGui had the keyboard during the last frame).
    void keys(std::vector<Edit>& edits) {
        if (!ImGui::GetIO().WantCaptureKeyboard) {
            for (const KeyPress& press : input_.keys) {
                const int key = press.key;
                if (key == GLFW_KEY_S && (press.mods & GLFW_MOD_CONTROL)) {
                    saveScene();
                    continue;
                }
                switch (key) {
                    case GLFW_KEY_ESCAPE:
                    case GLFW_KEY_Q: glfwSetWindowShouldClose(win_, GLFW_TRUE); break;
                    case GLFW_KEY_TAB:
                    case GLFW_KEY_F1: panel_ = !panel_; break;
                    case GLFW_KEY_R: edits.push_back(ResetCamera{}); break;
                    case GLFW_KEY_S:
                    case GLFW_KEY_E:
                        if (session_.hasImage()) {
                            const std::string path = shotPath(key == GLFW_KEY_S ? "png" : "exr");
                            saveImage(path, session_.image());
                            say("saved " + path);
                        }
                        break;
                    case GLFW_KEY_W:
                        captureWindow_ = true;
                        capturePath_ = shotPath("png");
                        break;
                    default: break;
                }
            }
        }
        input_.keys.clear();
    }

    // An edit the state refuses is reported and skipped.
    void apply(const std::vector<Edit>& edits) {
        for (const Edit& e : edits) {
            try {
                session_.apply(e);
            } catch (const std::invalid_argument& err) {
                say(fmt::format("{}: {}", describe(e), err.what()));
            }
        }
    }

    // Renders when the session wants to (every frame when headless) and tone-maps the render to
    // the window's pixels when it changed or the window did. Returns whether it rendered.
    bool render(bool moving) {
        const std::uint32_t left = imageLeft();
        session_.setViewport(int(presenter_.width() - left), int(presenter_.height()));
        session_.setMoving(moving);
        if (headless_) session_.forceNextFrame();
        const bool rendered = session_.frame();
        if (rendered || left != shownLeft_ || pixels_.size() != std::size_t(presenter_.width()) * presenter_.height() * 4)
            displayPixels(session_.image(), presenter_.width(), presenter_.height(), left, presenter_.bgra(),
                          session_.state().settings().exposure, session_.state().scene().environment, pixels_);
        shownLeft_ = left;
        return rendered;
    }

    // The panel shows the frame just rendered; what it changes applies to the next.
    void drawUi() {
        ImGui_ImplVulkan_NewFrame();
        ImGui_ImplGlfw_NewFrame();
        ImGui::NewFrame();
        if (panel_)
            panelEdits_ = buildPanel(session_, context_, presenter_.width(), presenter_.height(), panelWidth_, save_);
        drawDiagnostics(session_, presenter_.height(), imageLeft(), message_);
        ImGui::Render();
        if (save_.requested) {
            save_.requested = false;
            saveScene();
        }
    }

    // Presents the frame, saving the whole window when W asked for it (or --window-screenshot, on
    // the last headless frame). Returns false when the window was resized and the frame must be redone.
    bool present() {
        const bool lastHeadless = headless_ && frame_ + 1 == options_.frames;
        std::vector<std::uint8_t> captured;
        const bool wantCapture = captureWindow_ || (lastHeadless && !options_.windowScreenshot.empty());
        if (!presenter_.present(pixels_, ImGui::GetDrawData(), wantCapture ? &captured : nullptr)) return false;
        if (wantCapture) {
            const std::string path = captureWindow_ ? capturePath_ : options_.windowScreenshot;
            saveImage(path, bytesToImage(captured, int(presenter_.width()), int(presenter_.height())));
            if (captureWindow_) say("saved " + path);
            captureWindow_ = false;
        }
        return true;
    }

    const ViewCliOptions& options_;
    vk::Context& context_;
    GLFWwindow* win_;
    Input& input_;
    ViewSession& session_;
    Presenter& presenter_;
    const bool headless_;
    const std::string stem_;  // of the screenshots' names
    bool panel_ = !options_.noPanel;
    int frame_ = 0;
    int shots_ = 0;
    std::string message_;
    std::chrono::steady_clock::time_point messageUntil_ = std::chrono::steady_clock::now();
    std::chrono::steady_clock::time_point lastPoll_ = std::chrono::steady_clock::now();
    double lastX_ = 0, lastY_ = 0;
    std::vector<std::uint8_t> pixels_;  // the window's, tone-mapped
    bool captureWindow_ = false;
    std::string capturePath_;
    std::vector<Edit> panelEdits_;
    float panelWidth_ = kPanelWidth;  // the panel's width while open (0 while collapsed)
    std::uint32_t shownLeft_ = 0;     // the image's left edge in pixels_
    SaveBox save_;
};

// The session and its window's frames; returns the exit code of the frames.
int runFrames(const ViewCliOptions& options, const std::string& sceneName, vk::Context& context, GLFWwindow* win,
              Input& input, ViewState state) {
    auto session = std::make_unique<ViewSession>(context, std::move(state), options.scene);
    session->setOverrides(commandOverrides(std::nullopt, std::nullopt, options.slices, options.sets));
    auto presenter = std::make_unique<Presenter>(context, win);
    int exitCode = kExitOk;
    try {
        FrameLoop loop(options, sceneName, context, win, input, *session, *presenter);
        loop.run();
        if (loop.headless()) exitCode = loop.finishHeadless();
    } catch (const std::exception& e) {
        fmt::print(stderr, "caustica view: error: {}\n", e.what());
        exitCode = kExitFailure;
    }
    vkDeviceWaitIdle(context.device());
    presenter.reset();
    session.reset();
    return exitCode;
}

int runView(ViewCliOptions options) {
    // A screenshot asks for a picture: without --frames, one frame.
    if (options.frames == 0 && (!options.screenshot.empty() || !options.windowScreenshot.empty())) options.frames = 1;
    if (options.frames < 0) {
        fmt::print(stderr, "caustica view: error: --frames must not be negative, got {}\n", options.frames);
        return kExitInvalid;
    }
    SyntaxTree source;
    const std::optional<Scene> scene =
        loadSceneWithOverrides("view", options.scene, std::nullopt, std::nullopt, options.slices, options.sets, &source);
    if (!scene) return kExitInvalid;
    // The window's size is the render's: a --set of the scene's size would change nothing.
    for (const std::string& set : options.sets) {
        const Override o = setArgument(set);
        if (o.path == "width" || o.path == "height" || o.path == "render.width" || o.path == "render.height")
            fmt::print(stderr, "caustica view: warning: {}: the viewer renders at its window's size; use --width and --height\n",
                       o.label);
    }
    if (options.width < 16 || options.height < 16 || options.width > kMaxImageSize || options.height > kMaxImageSize) {
        fmt::print(stderr, "caustica view: error: --width {} --height {}: the window size must be within 16..{}\n",
                   options.width, options.height, kMaxImageSize);
        return kExitInvalid;
    }
    try {  // before the frames, not after them
        for (const std::string* shot : {&options.screenshot, &options.windowScreenshot})
            if (!shot->empty()) checkImageExtension(*shot);
    } catch (const ImageIoError& e) {
        fmt::print(stderr, "caustica view: error: {}\n", e.what());
        return kExitInvalid;
    }
    ViewState state(*scene);
    state.setSource(std::move(source));
    if (!applyViewOptions(options, state)) return kExitInvalid;

    std::unique_ptr<Window> window = openWindow(options);
    if (!window) return kExitFailure;
    int openCode = kExitOk;
    std::unique_ptr<vk::Context> context = openViewContext(options, openCode);
    if (!context) return openCode;

    Input input;
    startInput(window->get(), input);
    const int exitCode = runFrames(options, scene->name, *context, window->get(), input, std::move(state));
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    std::fflush(stdout);
    const int validation = context->validationEnabled() ? validationExitCode("view", *context) : kExitOk;
    context.reset();
    window.reset();
    return exitCode != kExitOk ? exitCode : validation;
}

const RegisterCommand registerView(35, [](CLI::App& app) -> std::function<int()> {
    auto options = std::make_shared<ViewCliOptions>();
    CLI::App* sub = app.add_subcommand("view", "Open a window that renders a scene interactively (GLFW, Dear ImGui)");
    sub->footer(kKeys);
    sub->add_option("scene", options->scene, "Scene file (watched: saving it reloads it)")->required();
    sub->add_option("--width", options->width, "Window width in pixels")->capture_default_str();
    sub->add_option("--height", options->height, "Window height in pixels")->capture_default_str();
    sub->add_option("--scale", options->scale, "Render resolution relative to the window (default 0.5)");
    sub->add_option("--slices", options->slices, "Number of planes of the sweep (overrides the scene)");
    sub->add_option("--set", options->sets,
                    "Override any scene value, PATH=VALUE (as for `caustica render`: camera.fov=30, "
                    "material.glass.ior=1.33, ...; kept when the file reloads and in the saved scene)")
        ->take_all();
    sub->add_option("--frames", options->frames,
                    "Render this many frames, then save the screenshots and exit (for scripts and tests)");
    sub->add_option("--screenshot", options->screenshot,
                    "Save the last frame's render (.exr linear, .png 8-bit sRGB) and exit; without --frames, "
                    "after one frame");
    sub->add_option("--window-screenshot", options->windowScreenshot,
                    "Save the last frame's whole window, panel included (PNG), and exit; without --frames, after "
                    "one frame");
    sub->add_option("--shot-dir", options->shotDir, "Folder for the screenshots taken with S, E and W")
        ->capture_default_str();
    sub->add_flag("--no-refine", options->noRefine, "Do not refine (more slices) while the view is still");
    sub->add_flag("--no-panel", options->noPanel, "Start with the panel hidden");
    sub->add_option("--device", options->device, "Vulkan device: index or part of its name (see `caustica devices`)");
    sub->add_flag("--validate", options->validate,
                  "Run with the Vulkan validation layer; any message fails the command (also CAUSTICA_VALIDATE=1)");
    return [sub, options]() { return sub->parsed() ? runView(*options) : -1; };
});

}  // namespace

}  // namespace caustica::cli
