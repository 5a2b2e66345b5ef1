// Transfer functions and graded index (docs/method.md, "Transfer functions and graded index"):
// a material's ior, absorption, scattering and emission as piecewise-linear functions of F'
// inside its object. The scene language's block and its located errors, the formatter, the C++
// evaluation against the device's (scene.glsl), the graded march (gradedStep) against the ray
// equation's exact solutions (a linear gradient, a GRIN rod's focal length), and the sweep and
// the reference against Beer-Lambert integrated in C++ through an absorber that varies with F'
// (a smooth one and a stiff one), and against each other at a GRIN rod's focus. The
// specialization: test_specialization.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <glm/glm.hpp>

#include <caustica/bindings.hpp>
#include <caustica/dsl/format.hpp>
#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>
#include <caustica/features.hpp>
#include <caustica/pack.hpp>
#include <caustica/reference.hpp>
#include <caustica/renderer.hpp>
#include <caustica/vk/commands.hpp>
#include <caustica/vk/pipeline.hpp>
#include <caustica/test_shaders/transfer_probe.h>
#include <caustica_shared.h>
#include <reference_shared.h>

#include "render_test.hpp"
#include "view_state.hpp"

using namespace caustica;
using test::VulkanTest;

namespace {

using Lines = std::vector<std::string>;

Lines diagnostics(const std::string& text) {
    Lines out;
    for (auto& d : parseSceneText(text, "t.scene").diagnostics) out.push_back(d.str());
    return out;
}

// A scene whose material `m` (line 2) is `material`, used by a ball.
std::string withMaterial(const std::string& material) {
    return "light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial m { " + material +
           " }\nobject o { material m sphere { center 0 0 0 radius 1 } }\n";
}

const Material& onlyMaterial(const Scene& s) { return s.materials.at(0); }

std::vector<TransferPoint> points(std::initializer_list<std::pair<double, glm::dvec3>> list) {
    std::vector<TransferPoint> out;
    for (auto& [at, v] : list) out.push_back({at, v, {}});
    return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The scene language

TEST(Transfer, ParsesEachKeyOverThePointsThatNameIt) {
    const Scene s = parseScene(withMaterial("ior 1.45 absorption 0.1 0.1 0.1 transfer { at 0 ior 1.45 absorption 0 0 0 "
                                            "at 0.2 absorption 4 1 1  at 0.3 ior 1.65  at 0.5 scattering 2 2 2 "
                                            "emission 0.4 0.1 0 }"),
                               "t.scene");
    const TransferFunction& t = onlyMaterial(s).transfer;
    ASSERT_TRUE(t.given());
    ASSERT_EQ(t.points(TransferKey::Ior).size(), 2u);
    ASSERT_EQ(t.points(TransferKey::Absorption).size(), 2u);
    ASSERT_EQ(t.points(TransferKey::Scattering).size(), 1u);
    ASSERT_EQ(t.points(TransferKey::Emission).size(), 1u);
    EXPECT_EQ(t.points(TransferKey::Ior)[1].at, 0.3);
    EXPECT_EQ(t.points(TransferKey::Ior)[1].value.x, 1.65);
    EXPECT_EQ(t.points(TransferKey::Absorption)[1].at, 0.2);
    EXPECT_EQ(t.points(TransferKey::Absorption)[1].value, glm::dvec3(4, 1, 1));
    EXPECT_EQ(t.points(TransferKey::Emission)[0].value, glm::dvec3(0.4, 0.1, 0));
    // A material without the block has none.
    EXPECT_FALSE(onlyMaterial(parseScene(withMaterial("ior 1.5"), "t.scene")).transfer.given());
}

TEST(Transfer, EvaluatesPiecewiseLinearAndClampsAtTheEnds) {
    const auto p = points({{0.0, glm::dvec3(1, 2, 3)}, {0.2, glm::dvec3(3, 2, 1)}, {0.6, glm::dvec3(5, 0, 1)}});
    const glm::dvec3 none(7.0);
    EXPECT_EQ(evaluateTransfer({}, 0.3, none), none);  // no points: the constant
    EXPECT_EQ(evaluateTransfer(p, -1.0, none), glm::dvec3(1, 2, 3));
    EXPECT_EQ(evaluateTransfer(p, 0.0, none), glm::dvec3(1, 2, 3));
    EXPECT_EQ(evaluateTransfer(p, 5.0, none), glm::dvec3(5, 0, 1));
    const glm::dvec3 mid = evaluateTransfer(p, 0.1, none);
    EXPECT_NEAR(mid.x, 2.0, 1e-12);
    EXPECT_NEAR(mid.y, 2.0, 1e-12);
    EXPECT_NEAR(mid.z, 2.0, 1e-12);
    const glm::dvec3 late = evaluateTransfer(p, 0.5, none);
    EXPECT_NEAR(late.x, 4.5, 1e-12);
    EXPECT_NEAR(late.y, 0.5, 1e-12);
    EXPECT_NEAR(late.z, 1.0, 1e-12);
    // One point: that value everywhere.
    EXPECT_EQ(evaluateTransfer(points({{0.4, glm::dvec3(2.0)}}), -3.0, none), glm::dvec3(2.0));
}

TEST(Transfer, ErrorsAreLocated) {
    struct Case {
        std::string material;
        std::string message;
    };
    const Case cases[] = {
        {"ior 1.5 transfer { at 0.3 ior 1.5 at 0.1 ior 1.6 }",
         "t.scene:2:51: error: 'at' values must increase: 0.1 follows 0.3 (at 2:33)"},
        {"ior 1.5 transfer { at 0 absorption 1 -2 0 }", "t.scene:2:51: error: 'absorption' must not be negative, got -2"},
        {"ior 1.5 transfer { at 0 ior 0 }", "t.scene:2:42: error: 'ior' must be positive, got 0"},
        {"albedo 0.5 0.5 0.5 transfer { at 0 ior 1.5 }",
         "t.scene:2:33: error: 'transfer' is not used by an opaque material (one without 'ior'): only a transparent "
         "object has an inside for it"},
        {"ior 1.5 transfer { at 0 colour 1 1 1 }", "t.scene:2:38: error: unknown keyword 'colour' in 'transfer'"},
        {"ior 1.5 transfer { ior 1.6 at 0 }",
         "t.scene:2:33: error: 'ior' before the first 'at' in 'transfer': say where it holds, e.g. at 0 ior ..."},
        {"ior 1.5 transfer { at 0 absorption 1 1 }", "t.scene:2:38: error: 'absorption' takes 3 numbers in 'transfer', got 2"},
        {"ior 1.5 transfer { at 0 ior 1.5 ior 1.6 }", "t.scene:2:46: error: duplicate 'ior' at 0 (one value per key and point)"},
        {"ior 1.5 transfer { at 0 }", "t.scene:2:33: error: 'at 0' gives no values: follow it with keys, e.g. at 0 ior 1.5"},
        {"ior 1.5 transfer { }", "t.scene:2:22: error: 'transfer' is empty: give points, e.g. transfer { at 0 ior 1.5  at 0.3 ior 1.6 }"},
        {"ior 1.5 transfer { at 0 ior 1.5 } transfer { at 0 ior 1.6 }",
         "t.scene:2:48: error: duplicate 'transfer' (first given at 2:22)"},
    };
    for (const Case& c : cases) {
        const Lines got = diagnostics(withMaterial(c.material));
        EXPECT_NE(std::find(got.begin(), got.end(), c.message), got.end())
            << c.material << "\n  wanted: " << c.message << "\n  got:\n    " << fmt::format("{}", fmt::join(got, "\n    "));
    }
}

TEST(Transfer, FormatKeepsTheBlock) {
    const std::string text = withMaterial("transfer { at 0 ior 1.45 absorption 0 0 0 at 0.3 ior 1.65 } ior 1.45");
    const std::string formatted = formatSceneText(text, "t.scene");
    EXPECT_NE(formatted.find("transfer { at 0 ior 1.45 absorption 0 0 0 at 0.3 ior 1.65 }"), std::string::npos) << formatted;
    EXPECT_EQ(formatSceneText(formatted, "t.scene"), formatted);  // canonical: formatting again keeps it
    const Scene a = parseScene(text, "t.scene"), b = parseScene(formatted, "t.scene");
    for (int k = 0; k < kTransferKeys; ++k) {
        const auto &pa = onlyMaterial(a).transfer.keys[std::size_t(k)], &pb = onlyMaterial(b).transfer.keys[std::size_t(k)];
        ASSERT_EQ(pa.size(), pb.size());
        for (std::size_t i = 0; i < pa.size(); ++i) {
            EXPECT_EQ(pa[i].at, pb[i].at);
            EXPECT_EQ(pa[i].value, pb[i].value);
        }
    }
}

// --set material.NAME.transfer.N.KEY: point N's `at` or the value of a key there, replaced or
// added, checked as the file's values are.
TEST(Transfer, OverridesSetAPointsValuesAndPlace) {
    const std::string text = withMaterial("ior 1.5 transfer { at 0 ior 1.5  at 0.3 ior 1.6 }");
    auto apply = [&](const std::vector<std::string>& sets) {
        std::vector<Override> overrides;
        for (const auto& set : sets) overrides.push_back(setArgument(set));
        return parseSceneText(text, "t.scene", overrides);
    };
    const LoadResult r = apply({"material.m.transfer.1.ior=1.7", "material.m.transfer.1.at=0.4",
                                "material.m.transfer.0.absorption=1,2,3"});
    ASSERT_TRUE(r.ok()) << r.diagnostics.front().str();
    const TransferFunction& t = onlyMaterial(*r.scene).transfer;
    ASSERT_EQ(t.points(TransferKey::Ior).size(), 2u);
    EXPECT_EQ(t.points(TransferKey::Ior)[1].at, 0.4);
    EXPECT_EQ(t.points(TransferKey::Ior)[1].value.x, 1.7);
    ASSERT_EQ(t.points(TransferKey::Absorption).size(), 1u);
    EXPECT_EQ(t.points(TransferKey::Absorption)[0].at, 0.0);
    EXPECT_EQ(t.points(TransferKey::Absorption)[0].value, glm::dvec3(1, 2, 3));
    auto firstError = [&](const std::string& set) {
        const LoadResult bad = apply({set});
        EXPECT_FALSE(bad.ok()) << set;
        return bad.diagnostics.empty() ? std::string() : bad.diagnostics.front().str();
    };
    EXPECT_EQ(firstError("material.m.transfer.1.at=-1"),
              "--set material.m.transfer.1.at=-1: error: 'at' values must increase: -1 follows 0 (at 2:33)");
    EXPECT_EQ(firstError("material.m.transfer.2.ior=1.7").rfind("--set material.m.transfer.2.ior=1.7: error: no transfer "
                                                                  "point '2': material 'm' has 2 (0 to 1)",
                                                                  0),
              0u);
}

// The viewer's material editor moves a point and changes its value; the saved scene has them.
TEST(Transfer, ViewerEditsOfPointsAreSaved) {
    const std::string text = withMaterial("ior 1.5 transfer { at 0 ior 1.5 absorption 0 0 0  at 0.3 ior 1.6 }");
    const SyntaxTree source = parseSyntax(text, "t.scene");
    view::ViewState state(parseScene(text, "t.scene"));
    state.setSource(source);
    Material m = state.scene().materials[0];
    m.transfer.keys[std::size_t(TransferKey::Ior)][1].at = 0.45;
    m.transfer.keys[std::size_t(TransferKey::Ior)][1].value.x = 1.7;
    m.transfer.keys[std::size_t(TransferKey::Absorption)][0].value = {1, 0.5, 0.25};
    state.apply(view::SetMaterial{0, m});
    const Scene saved = parseScene(state.sceneText(), "t.scene");
    const TransferFunction& t = onlyMaterial(saved).transfer;
    ASSERT_EQ(t.points(TransferKey::Ior).size(), 2u);
    EXPECT_EQ(t.points(TransferKey::Ior)[1].at, 0.45);
    EXPECT_EQ(t.points(TransferKey::Ior)[1].value.x, 1.7);
    ASSERT_EQ(t.points(TransferKey::Absorption).size(), 1u);
    EXPECT_EQ(t.points(TransferKey::Absorption)[0].value, glm::dvec3(1, 0.5, 0.25));
    // Points out of order are refused, as the file's are.
    m.transfer.keys[std::size_t(TransferKey::Ior)][1].at = -1.0;
    EXPECT_THROW(state.apply(view::SetMaterial{0, m}), std::invalid_argument);
}

TEST(Transfer, PacksTheSurfaceIndexAndTheTable) {
    const Scene s = parseScene(withMaterial("ior 1.3 transfer { at 0 absorption 0 0 0 at 0.1 ior 1.45 at 0.3 ior 1.65 "
                                            "absorption 2 1 0 }"),
                               "t.scene");
    const PackedScene p = packScene(s);
    ASSERT_EQ(p.materials.size(), 1u);
    // The surface's index is the transfer function's at F' = 0 (clamped: its first point's).
    EXPECT_FLOAT_EQ(p.materials[0].ior, 1.45f);
    ASSERT_EQ(p.materials[0].transfer, 1u);
    ASSERT_EQ(p.transfer.size(), 1u + 4u);
    EXPECT_EQ(p.transfer[0].value, glm::vec3(2, 2, 0));  // the counts: ior, absorption, scattering
    EXPECT_EQ(p.transfer[0].at, 0.0f);                   // emission
    EXPECT_FLOAT_EQ(p.transfer[2].at, 0.3f);
    EXPECT_FLOAT_EQ(p.transfer[2].value.x, 1.65f);
    EXPECT_EQ(p.transfer[4].value, glm::vec3(2, 1, 0));
    const SceneFeatures f = deriveFeatures(s);
    EXPECT_TRUE(f.hasTransfer);
    EXPECT_TRUE(f.hasAbsorption);  // through the transfer function alone
    EXPECT_FALSE(deriveFeatures(parseScene(withMaterial("ior 1.5"), "t.scene")).hasTransfer);
}

// ---------------------------------------------------------------------------------------------
// The device: scene.glsl's evaluation and the graded march (tests/shaders/transfer_probe.comp)

namespace {

struct ProbeSample {
    glm::vec4 a, b;  // (x, mode), (d, stop)
};

// Runs the probe over `samples` on the packed `scene`: two vec4 out per sample.
std::vector<glm::vec4> runProbe(vk::Context& context, const Scene& scene, const std::vector<ProbeSample>& samples) {
    const PackedScene packed = packScene(scene);
    const gpu::FrameParams frame = makeFrameParams(scene);
    ReferenceLayout layout(context);
    vk::PipelineCache cache(context, layout.pipelineLayout());
    vk::CommandStream stream(context, "transfer probe commands");
    const VkBufferUsageFlags usage =
        VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
    std::vector<vk::Buffer> buffers;
    auto input = [&](std::uint32_t binding, const void* data, std::size_t bytes) {
        buffers.emplace_back(context, std::max<std::size_t>(bytes, 16), usage, vk::MemoryUse::DeviceLocal,
                             layout.spec(binding).name);
        if (bytes > 0) vk::upload(stream, buffers.back(), data, bytes);
        layout.bind(binding, buffers.back());
    };
    auto array = [&](std::uint32_t binding, const auto& v) { input(binding, v.data(), v.size() * sizeof(v[0])); };
    input(gpu::BINDING_FRAME, &frame, sizeof frame);
    array(gpu::BINDING_SHAPES, packed.shapes);
    array(gpu::BINDING_PERTURBATIONS, packed.perturbations);
    array(gpu::BINDING_NODES, packed.nodes);
    array(gpu::BINDING_OBJECTS, packed.objects);
    array(gpu::BINDING_MATERIALS, packed.materials);
    array(gpu::BINDING_TRANSFER, packed.transfer);
    array(gpu::BINDING_REF_CAMERA, samples);
    vk::Buffer out(context, sizeof(glm::vec4) * 2 * samples.size(), usage, vk::MemoryUse::DeviceLocal, "transfer probe output");
    layout.bind(gpu::BINDING_REF_SPLAT, out);
    vk::Recorder rec(stream.begin());
    rec.bindDescriptorSet(layout.pipelineLayout(), layout.set());
    rec.bindPipeline(cache.get(CAUSTICA_SHADER(transfer_probe)));
    rec.dispatchCovering(std::uint32_t(samples.size()), 1, 64, 1);
    stream.submit();
    std::vector<glm::vec4> result(2 * samples.size());
    vk::download(stream, out, result.data(), result.size() * sizeof(glm::vec4));
    return result;
}

// A slab whose F' = 0.5 - x (a plane's quadric: the signed distance inside it), clipped by the
// bounds, with `material`.
std::string slab(const std::string& material) {
    return "light { direction 0 -1 -0.2 irradiance 1 1 1 }\nbounds { min -1 -1 -1 max 1 1 1 }\nmaterial m { " + material +
           " }\nobject slab { material m plane { point 0.5 0 0 normal 1 0 0 } }\n";
}

}  // namespace

// absorptionAt, scatteringAt, emissionAt and iorAt at points of known F' against evaluateTransfer:
// every key its own function (the ior's points are not the absorption's), clamped at both ends,
// and the material's constant for a key no point names.
TEST_F(VulkanTest, TransferEvaluationOnTheDeviceMatchesCpp) {
    const Scene scene = parseScene(slab("ior 1.4 absorption 0.5 0.25 0.125 transfer { at 0.1 ior 1.4 absorption 0 0 0 "
                                        "at 0.25 absorption 3 1 0.5 at 0.4 ior 1.8 at 0.7 scattering 2 1 0 at 0.9 "
                                        "scattering 0 1 2 absorption 1 1 1 }"),
                                   "slab.scene");
    const Material& m = scene.materials[0];
    std::vector<ProbeSample> samples;
    std::vector<double> fs;
    for (int i = 0; i <= 120; ++i) {
        const double f = -0.1 + 1.2 * i / 120.0;  // beyond both ends
        fs.push_back(f);
        samples.push_back({glm::vec4(float(0.5 - f), 0.1f, -0.2f, 0.0f), glm::vec4(0, -1, 0, 0)});
    }
    const std::vector<glm::vec4> out = runProbe(context(), scene, samples);
    for (std::size_t i = 0; i < fs.size(); ++i) {
        const double f = fs[i];
        const glm::dvec3 sigma = evaluateTransfer(m.transfer.points(TransferKey::Absorption), f, m.absorption);
        const double n = evaluateTransfer(m.transfer.points(TransferKey::Ior), f, glm::dvec3(m.ior)).x;
        const glm::dvec3 s = evaluateTransfer(m.transfer.points(TransferKey::Scattering), f, glm::dvec3(0.0));
        const glm::dvec4 a(out[2 * i]), b(out[2 * i + 1]);
        for (int c = 0; c < 3; ++c) {
            EXPECT_NEAR(a[c], sigma[c], 1e-4) << "absorption at F' = " << f;
            EXPECT_NEAR(b[c], s[c], 1e-4) << "scattering at F' = " << f;
        }
        EXPECT_NEAR(a.w, n, 1e-5) << "ior at F' = " << f;
        EXPECT_EQ(b.w, 0.0) << "emission (no points: the material's 0) at F' = " << f;
    }
    // The keys are independent: at F' = 0.4 the ior has its last point, the absorption is between
    // its second and third.
    const glm::dvec3 at04 = evaluateTransfer(m.transfer.points(TransferKey::Absorption), 0.4, m.absorption);
    EXPECT_NEAR(at04.x, 3.0 - 2.0 * (0.15 / 0.65), 1e-12);
}

// A ray in a linear gradient n = n1 + k u (u the distance moved toward the higher index), entering
// perpendicular to it: n d_y is conserved, and the exact path is the catenary
// u(Y) = (n1 / k) (cosh(k Y / n1) - 1) after a fall Y. The march's landing point within 1 % of
// the deviation, its direction within 1e-3 of the invariant's.
TEST_F(VulkanTest, GradedMarchFollowsTheLinearGradientsArc) {
    // n(F') = 1.5 + 0.3 F' with F' = 0.5 - x: k = 0.3 toward -x.
    const Scene scene = parseScene(slab("ior 1.5 transfer { at 0 ior 1.5 at 1 ior 1.8 }"), "slab.scene");
    const double k = 0.3, y0 = 0.9, stop = -0.9, fall = y0 - stop;
    std::vector<ProbeSample> samples;
    const double starts[] = {0.45, 0.3, 0.1};
    for (double x0 : starts) samples.push_back({glm::vec4(float(x0), float(y0), 0.2f, 1.0f), glm::vec4(0, -1, 0, float(stop))});
    const std::vector<glm::vec4> out = runProbe(context(), scene, samples);
    for (std::size_t i = 0; i < std::size(starts); ++i) {
        const double x0 = starts[i], n1 = 1.5 + k * (0.5 - x0);
        const double u = (n1 / k) * (std::cosh(k * fall / n1) - 1.0);
        const glm::dvec3 end(out[2 * i]), d(out[2 * i + 1]);
        const double deviation = x0 - end.x;
        EXPECT_GT(u, 0.2);
        EXPECT_NEAR(deviation, u, 0.01 * u) << "start x " << x0 << ", " << out[2 * i].w << " steps";
        EXPECT_NEAR(end.y, stop, 1e-5);
        EXPECT_NEAR(end.z, 0.2, 1e-5);  // nothing pushes it across the plane of incidence
        const double n2 = 1.5 + k * (0.5 - end.x);
        EXPECT_NEAR(n2 * d.y, -n1, 1e-3) << "n d_y is conserved";
        std::printf("[transfer] linear gradient from x %.2f: deviation %.5f, exact %.5f (%.2g %%), %d steps\n", x0,
                    deviation, u, 100.0 * (deviation - u) / u, int(out[2 * i].w));
    }
}

// A GRIN rod: a cylinder of radius R along y with n = n0 (1 - A r^2 / 2), linear in the
// cylinder's F' = 1 - r^2 / R^2. Paraxial rays follow r = r0 cos(sqrt(A) z); after a rod of length
// L they leave its flat face (Snell's law into air) and meet the axis at the back focal distance
// 1 / (n0 sqrt(A) tan(sqrt(A) L)). The march's, within 2 %.
TEST_F(VulkanTest, GradedRodFocusesAtItsFocalLength) {
    const double R = 0.3, n0 = 1.6, nSurface = 1.5, A = 2.0 * (1.0 - nSurface / n0) / (R * R), L = 0.9;
    const Scene scene = parseScene(
        fmt::format("light {{ direction 0 -1 -0.2 irradiance 1 1 1 }}\nbounds {{ min -1 -1 -1 max 1 1 1 }}\n"
                    "material m {{ ior {} transfer {{ at 0 ior {} at 1 ior {} }} }}\n"
                    "object rod {{ material m cylinder {{ center 0 0 0 axis 0 1 0 radius {} }} }}\n",
                    nSurface, nSurface, n0, R),
        "rod.scene");
    const double y0 = 0.9, stop = y0 - L;
    const double want = 1.0 / (n0 * std::sqrt(A) * std::tan(std::sqrt(A) * L));
    std::vector<ProbeSample> samples;
    const double radii[] = {0.01, 0.02, 0.04};
    for (double r0 : radii) samples.push_back({glm::vec4(float(r0), float(y0), 0.0f, 1.0f), glm::vec4(0, -1, 0, float(stop))});
    const std::vector<glm::vec4> out = runProbe(context(), scene, samples);
    for (std::size_t i = 0; i < std::size(radii); ++i) {
        const glm::dvec3 end(out[2 * i]), d(out[2 * i + 1]);
        const double r = end.x, n = n0 * (1.0 - A * r * r / 2.0);
        // Out through the flat face (normal -y) into air: the component across it times n is kept.
        const double across = n * d.x, along = std::sqrt(std::max(1.0 - across * across, 0.0));
        ASSERT_LT(across, 0.0) << "the ray turns toward the axis";
        const double focal = r / (-across / along);
        EXPECT_NEAR(focal, want, 0.02 * want) << "ray from r " << radii[i];
        std::printf("[transfer] GRIN rod, ray from r %.2f: focal length %.4f, paraxial formula %.4f (%.2g %%)\n", radii[i],
                    focal, want, 100.0 * (focal - want) / want);
    }
}

// ---------------------------------------------------------------------------------------------
// The sweep and the reference through an absorber whose absorption varies with F'

namespace {

class TransferRender : public test::RenderTest {};

// A ball of index 1 (no refraction, no Fresnel: the view rays go straight) whose absorption is
// `transfer`, in front of a constant environment of radiance 1, no light: each pixel shows
// exp(-integral of sigma(F'(x)) along its ray).
std::string absorberBall(const std::string& transfer) {
    return fmt::format(R"(
render {{ width 48 height 36 slices 16 }}
camera {{ eye 0 0 3  target 0 0 0  up 0 1 0  fov 30 }}
light {{ direction 0 -0.2 -1  irradiance 0 0 0 }}
environment {{ radiance 1 1 1 }}
bounds {{ min -1 -1 -1  max 1 1 1 }}
material body {{ ior 1  transfer {{ {} }} }}
object ball {{ material body  sphere {{ center 0 0 0 radius 0.6 }} }}
)",
                       transfer);
}

// The pixel's ray as the view rays start (view_trace.comp): through the pixel's centre.
glm::dvec3 pixelRay(const gpu::FrameParams& f, int px, int py) {
    const glm::dvec2 ndc = (glm::dvec2(px, py) + 0.5) / glm::dvec2(f.width, f.height) * 2.0 - 1.0;
    return glm::normalize(glm::dvec3(f.forward) + ndc.x * double(f.tanHalfFov) * double(f.aspect) * glm::dvec3(f.right) -
                          ndc.y * double(f.tanHalfFov) * glm::dvec3(f.up));
}

// Transmittance along the ray from eye through the ball (radius R at the origin), Beer-Lambert
// integrated by 20000 midpoint steps of sigma(F') with F' = 1 - |x|^2 / R^2; the impact
// parameter's fraction of R in `impact`.
glm::dvec3 transmittance(const Material& m, const glm::dvec3& eye, const glm::dvec3& d, double R, double& impact) {
    const double b = glm::dot(eye, d), c = glm::dot(eye, eye) - R * R, disc = b * b - c;
    impact = std::sqrt(std::max(glm::dot(eye, eye) - b * b, 0.0)) / R;
    if (disc <= 0.0) return glm::dvec3(1.0);
    const double t0 = -b - std::sqrt(disc), t1 = -b + std::sqrt(disc);
    const int steps = 20000;
    glm::dvec3 tau(0.0);
    for (int i = 0; i < steps; ++i) {
        const glm::dvec3 x = eye + d * (t0 + (t1 - t0) * (i + 0.5) / steps);
        const double f = 1.0 - glm::dot(x, x) / (R * R);
        tau += evaluateTransfer(m.transfer.points(TransferKey::Absorption), f, m.absorption);
    }
    return glm::exp(-tau * ((t1 - t0) / steps));
}

struct AbsorberCase {
    const char* name;
    const char* transfer;
    double tolerance;  // relative, per pixel and channel, of the sweep against the integral
};
// Smooth: sigma rises from 0 at the surface to its top at F' = 0.5 (r = R / sqrt 2); stiff: it
// jumps there from 0 to 4 (opticalDepth integrates each step to where F' crosses the jump).
const AbsorberCase kAbsorbers[] = {
    {"Smooth", "at 0 absorption 0 0 0  at 0.5 absorption 3 1.5 0.5", 0.01},
    {"Stiff", "at 0.5 absorption 0 0 0  at 0.5001 absorption 4 2 1", 0.01},
};

}  // namespace

TEST_F(TransferRender, BeerLambertThroughAVaryingAbsorberMatchesTheIntegral) {
    for (const AbsorberCase& c : kAbsorbers) {
        const Scene scene = parseScene(absorberBall(c.transfer), "ball.scene");
        const gpu::FrameParams f = makeFrameParams(scene);
        const RenderResult r = renderer().render(scene);
        const Material& m = scene.materials[0];
        int inside = 0, failures = 0;
        double worst = 0.0, darkest = 1.0;
        for (int py = 0; py < r.image.height; ++py)
            for (int px = 0; px < r.image.width; ++px) {
                double impact;
                const glm::dvec3 want = transmittance(m, glm::dvec3(f.eye), pixelRay(f, px, py), 0.6, impact);
                const float* got = r.image.at(px, py);
                for (int ch = 0; ch < 3; ++ch) ASSERT_TRUE(std::isfinite(got[ch])) << c.name;
                if (impact > 0.9) continue;  // the silhouette: where the crossing's location matters most
                ++inside;
                for (int ch = 0; ch < 3; ++ch) {
                    darkest = std::min(darkest, want[ch]);
                    const double error = std::abs(got[ch] - want[ch]) / std::max(want[ch], 1e-3);
                    worst = std::max(worst, error);
                    if (!(error <= c.tolerance) && ++failures <= 8)
                        ADD_FAILURE() << fmt::format("{} pixel {},{} [{}]: sweep {:.5f}, integral {:.5f}", c.name, px, py, ch,
                                                     got[ch], want[ch]);
                }
            }
        EXPECT_GT(inside, 200) << c.name;
        EXPECT_LT(darkest, 0.5) << c.name << ": the absorber absorbs";
        EXPECT_EQ(failures, 0) << c.name;
        std::printf("[transfer] %s absorber: %d pixels, worst relative error %.3g %%\n", c.name, inside, 100.0 * worst);
    }
}

// The reference marches the same media (absorptionAt along the segments): its mean over the
// ball's inner pixels within 2 % of the integral's, the stiff absorber's too.
TEST_F(TransferRender, ReferenceAgreesWithTheIntegral) {
    for (const AbsorberCase& c : kAbsorbers) {
        const Scene scene = parseScene(absorberBall(c.transfer), "ball.scene");
        const gpu::FrameParams f = makeFrameParams(scene);
        ReferenceOptions options;
        options.spp = 8;
        const ImageRGBA ref = referenceRenderer().render(scene, options);
        const Material& m = scene.materials[0];
        glm::dvec3 sumRef(0.0), sumWant(0.0);
        for (int py = 0; py < ref.height; ++py)
            for (int px = 0; px < ref.width; ++px) {
                double impact;
                const glm::dvec3 want = transmittance(m, glm::dvec3(f.eye), pixelRay(f, px, py), 0.6, impact);
                if (impact > 0.85) continue;
                const float* got = ref.at(px, py);
                for (int ch = 0; ch < 3; ++ch) ASSERT_TRUE(std::isfinite(got[ch])) << c.name;
                sumRef += glm::dvec3(got[0], got[1], got[2]);
                sumWant += want;
            }
        for (int ch = 0; ch < 3; ++ch)
            EXPECT_NEAR(sumRef[ch] / sumWant[ch], 1.0, 0.02) << c.name << " channel " << ch;
        std::printf("[transfer] reference, %s absorber: mean against the integral %.4f %.4f %.4f\n", c.name,
                    sumRef.x / sumWant.x, sumRef.y / sumWant.y, sumRef.z / sumWant.z);
    }
}

// The GRIN rod of samples/grin-rod.scene (its back focal distance on the floor): the sweep and
// the reference both march its graded index and show the focus as a spot many times brighter
// than the open floor, at the same place.
TEST_F(TransferRender, GradedRodsFocusAgreesWithTheReference) {
    Scene scene = loadScene(std::string(CAUSTICA_SOURCE_DIR) + "/samples/grin-rod.scene");
    scene.render.width = 64;
    scene.render.height = 48;
    scene.render.slices = 48;
    const ImageRGBA sweep = renderer().render(scene).image;
    ReferenceOptions options;
    options.spp = 16;
    const ImageRGBA ref = referenceRenderer().render(scene, options);
    struct Peak {
        int x = 0, y = 0;
        double value = 0.0, floor = 0.0;
    };
    auto peak = [](const ImageRGBA& image) {
        Peak p;
        for (int y = image.height / 2; y < image.height; ++y)  // the floor under the rod
            for (int x = 0; x < image.width; ++x) {
                const float* v = image.at(x, y);
                EXPECT_TRUE(std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]));
                const double lum = (v[0] + v[1] + v[2]) / 3.0;
                if (lum > p.value) p = {x, y, lum, 0.0};
            }
        const float* open = image.at(image.width / 8, image.height - 2);  // lit floor, left of the rod
        p.floor = (open[0] + open[1] + open[2]) / 3.0;
        return p;
    };
    const Peak a = peak(sweep), b = peak(ref);
    std::printf("[transfer] GRIN rod focus: sweep %.3f at %d,%d (floor %.3f), reference %.3f at %d,%d (floor %.3f)\n",
                a.value, a.x, a.y, a.floor, b.value, b.x, b.y, b.floor);
    EXPECT_GT(a.value, 3.0 * a.floor);
    EXPECT_GT(b.value, 3.0 * b.floor);
    EXPECT_NEAR(a.floor, b.floor, 0.05 * b.floor);
    EXPECT_LE(std::abs(a.x - b.x), 2);
    EXPECT_LE(std::abs(a.y - b.y), 2);
}
