// The layered receivers (docs/method.md, "Layered receivers (eq. 5-7)"): a plastic (a diffuse
// layer under a dielectric coat) and a subsurface-scattering receiver under a coat. Their C++
// forms (caustica_shading.h, double precision) against numeric integration (energy, the
// directional albedo the environment term uses, the diffuse Fresnel fit), the shaders' forms on
// the device against the C++ ones, the sweep and the reference against the C++ BRDF on a lit
// floor, and the scene language's keys and errors (the specialization: test_specialization.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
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
#include <caustica/test_shaders/layered_probe.h>
#include <caustica_shading.h>
#include <caustica_shared.h>

#include "render_test.hpp"
#include "sweep_test.hpp"

using namespace caustica;
using shading::coatedLayerCos;
using shading::diffuseFresnelInside;
using shading::fresnelDielectric;
using shading::receiverBrdfCos;
using shading::receiverDirectionalAlbedo;
using shading::receiverLayeredBrdfCos;

namespace {

constexpr double kPi = 3.14159265358979323846;
const glm::dvec3 kUp(0, 0, 1);

glm::dvec3 around(const glm::dvec3& n, double cosTheta, double phi) {
    const glm::dvec3 a = std::abs(n.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
    const glm::dvec3 t = glm::normalize(glm::cross(n, a)), b = glm::cross(n, t);
    const double sinTheta = std::sqrt(std::max(0.0, 1.0 - cosTheta * cosTheta));
    return glm::normalize(cosTheta * n + sinTheta * (std::cos(phi) * t + std::sin(phi) * b));
}

struct Layered {
    glm::dvec3 albedo;
    double roughness, coat;
    bool subsurface;
    glm::dvec3 brdfCos(const glm::dvec3& v, const glm::dvec3& l) const {
        return receiverLayeredBrdfCos(albedo, 1.0, roughness, coat, subsurface, kUp, v, l);
    }
};

// Integral over the hemisphere of light directions of f(v, l) (already times n.l), by the
// midpoint rule in (n.l, azimuth) with the lobe's peak direction as one of the azimuths' axes.
template <class F>
glm::dvec3 hemisphere(F f, int rings, int sectors) {
    glm::dvec3 sum(0.0);
    for (int i = 0; i < rings; ++i) {
        // Rings denser toward the horizon and the pole: mu = sin^2 spacing.
        const double t0 = double(i) / rings, t1 = double(i + 1) / rings, tm = 0.5 * (t0 + t1);
        const double mu0 = std::sin(0.5 * kPi * t0) * std::sin(0.5 * kPi * t0);
        const double mu1 = std::sin(0.5 * kPi * t1) * std::sin(0.5 * kPi * t1);
        const double mu = std::sin(0.5 * kPi * tm) * std::sin(0.5 * kPi * tm);
        for (int k = 0; k < sectors; ++k) {
            const double phi = 2.0 * kPi * (k + 0.5) / sectors;
            sum += f(around(kUp, mu, phi)) * ((mu1 - mu0) * 2.0 * kPi / sectors);
        }
    }
    return sum;
}

// ---------------------------------------------------------------------------------------------
// The C++ forms

TEST(Layered, WithoutACoatItIsTheReceiverBrdf) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < 2000; ++i) {
        const glm::dvec3 n = around(kUp, 2.0 * u(rng) - 1.0, 2.0 * kPi * u(rng));
        const glm::dvec3 v = around(n, 2.0 * u(rng) - 1.0, 2.0 * kPi * u(rng));
        const glm::dvec3 l = around(n, 2.0 * u(rng) - 1.0, 2.0 * kPi * u(rng));
        const glm::dvec3 albedo(u(rng), u(rng), u(rng));
        const double s = u(rng), roughness = 0.05 + u(rng);
        for (double coat : {0.0, 1.0})
            for (bool subsurface : {false, true})
                EXPECT_EQ(receiverLayeredBrdfCos(albedo, s, roughness, coat, subsurface, n, v, l),
                          receiverBrdfCos(albedo, s, n, v, l));
        EXPECT_EQ(receiverDirectionalAlbedo(albedo, roughness, 0.0, false, glm::dot(n, v)), albedo);
    }
}

// The quadrature against the diffuse reflectance of the coat met from inside: integral of
// F(cos, n -> 1) 2 cos over the hemisphere (total internal reflection included); and
// Egan-Hilgeman's polynomial, which is off by more where the coat is dense (docs/method.md).
TEST(Layered, DiffuseFresnelInsideMatchesTheIntegral) {
    for (double n : {1.2, 1.33, 1.4, 1.5, 1.8, 2.0, 2.5, 3.0}) {
        double sum = 0.0;
        const int steps = 200000;
        for (int i = 0; i < steps; ++i) {
            const double mu = (i + 0.5) / steps;
            sum += fresnelDielectric(mu, n, 1.0) * 2.0 * mu / steps;
        }
        EXPECT_NEAR(diffuseFresnelInside(n), sum, 2e-4) << "coat " << n;
        const double eganHilgeman = -1.440 / (n * n) + 0.710 / n + 0.668 + 0.0636 * n;
        if (n >= 2.5) EXPECT_GT(std::abs(eganHilgeman - sum), 4e-3) << "coat " << n;
    }
}

// Energy: for every coat, albedo, roughness and incidence, what the receiver returns (coat
// highlight and layer) is at most what arrives, and the layer alone at most what the coat lets in.
TEST(Layered, NeverReturnsMoreThanArrives) {
    double most = 0.0, brightestPlastic = 0.0;
    for (double coat : {1.2, 1.5, 2.0, 2.5})
        for (double a : {0.0, 0.3, 0.7, 0.95, 1.0})
            for (double roughness : {0.1, 0.3, 1.0})
                for (bool subsurface : {false, true})
                    for (double nv : {1.0, 0.8, 0.5, 0.2, 0.05}) {
                        const Layered m{glm::dvec3(a), roughness, coat, subsurface};
                        const glm::dvec3 v = around(kUp, nv, 0.0);
                        const double total = hemisphere([&](const glm::dvec3& l) { return m.brdfCos(v, l); }, 160, 96).g;
                        const double layer = hemisphere(
                            [&](const glm::dvec3& l) {
                                return l.z > 0.0 ? coatedLayerCos(m.albedo, coat, subsurface, l.z, nv) : glm::dvec3(0.0);
                            },
                            160, 8).g;
                        const std::string what = fmt::format("coat {} albedo {} roughness {} subsurface {} n.v {}",
                                                             coat, a, roughness, subsurface, nv);
                        EXPECT_LE(total, 1.0 + 2e-3) << what;
                        EXPECT_LE(layer, 1.0 - fresnelDielectric(nv, 1.0, coat) + 2e-3) << what;
                        EXPECT_GE(layer, 0.0) << what;
                        most = std::max(most, total);
                        if (!subsurface && a == 1.0 && nv == 1.0) brightestPlastic = std::max(brightestPlastic, layer);
                    }
    // Not dark either: a white plastic returns nearly all that its coat lets in.
    EXPECT_GT(brightestPlastic, 0.9);
    std::printf("[layered] largest directional albedo %.4f; white plastic's layer at normal incidence %.4f\n", most,
                brightestPlastic);
}

// The plastic's layer falls off toward grazing view as E = (1 - F(a_i)) (1 - F(a_o)) does (eq. 5):
// the layer over E n.l is the same for every view angle, and vanishes at the horizon.
TEST(Layered, PlasticFallsOffAsTheCoatTransmits) {
    const glm::dvec3 albedo(0.7, 0.05, 0.05);
    for (double coat : {1.3, 1.5, 2.2})
        for (double nl : {0.9, 0.4}) {
            const double first = coatedLayerCos(albedo, coat, false, nl, 1.0).r /
                                 ((1.0 - fresnelDielectric(nl, 1.0, coat)) * (1.0 - fresnelDielectric(1.0, 1.0, coat)) * nl);
            for (double nv : {0.9, 0.5, 0.2, 0.05, 0.01}) {
                const double e = (1.0 - fresnelDielectric(nl, 1.0, coat)) * (1.0 - fresnelDielectric(nv, 1.0, coat));
                EXPECT_NEAR(coatedLayerCos(albedo, coat, false, nl, nv).r / (e * nl), first, 1e-12 * first);
            }
            EXPECT_LT(coatedLayerCos(albedo, coat, false, nl, 1e-6).r, 1e-4 * coatedLayerCos(albedo, coat, false, nl, 1.0).r);
            // And it is well below the uncoated Lambertian at grazing view (the coat reflects there).
            EXPECT_LT(coatedLayerCos(albedo, coat, false, nl, 0.1).r, 0.7 * albedo.r / kPi * nl);
        }
}

TEST(Layered, SubsurfaceIsFinitePositiveAndReciprocal) {
    for (double coat : {1.1, 1.4, 3.0})
        for (double a : {1e-6, 0.01, 0.3, 0.9, 0.999, 1.0})
            for (double nl : {1.0, 0.5, 1e-3})
                for (double nv : {1.0, 0.3, 1e-4}) {
                    const glm::dvec3 f = coatedLayerCos(glm::dvec3(a), coat, true, nl, nv);
                    const glm::dvec3 g = coatedLayerCos(glm::dvec3(a), coat, true, nv, nl);
                    EXPECT_TRUE(std::isfinite(f.r) && f.r > 0.0) << coat << " " << a << " " << nl << " " << nv << ": " << f.r;
                    EXPECT_NEAR(f.r / nl, g.r / nv, 1e-12 * f.r / nl);
                }
    // A higher albedo scatters more back.
    EXPECT_GT(coatedLayerCos(glm::dvec3(0.9), 1.4, true, 0.7, 0.7).r, coatedLayerCos(glm::dvec3(0.5), 1.4, true, 0.7, 0.7).r);
    // The whole BRDF is reciprocal too (coat highlight included).
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(0.05, 1.0);
    for (int i = 0; i < 200; ++i) {
        const Layered m{glm::dvec3(0.8), 0.3, 1.5, i % 2 == 1};
        const glm::dvec3 v = around(kUp, u(rng), 6.0 * u(rng)), l = around(kUp, u(rng), 6.0 * u(rng));
        EXPECT_NEAR(m.brdfCos(v, l).g / l.z, m.brdfCos(l, v).g / v.z, 1e-9 * m.brdfCos(v, l).g / l.z);
    }
}

// The environment term: receiverDirectionalAlbedo against fine integration of the BRDF, the
// layer (an 8-point quadrature) and the coat's highlight (32 half vectors).
TEST(Layered, DirectionalAlbedoMatchesNumericIntegration) {
    for (double roughness : {0.1, 0.3, 1.0})
    for (double coat : {1.2, 1.5, 2.5})
        for (bool subsurface : {false, true})
            for (double a : {0.2, 0.8, 1.0})
                for (double nv : {1.0, 0.6, 0.3, 0.1}) {
                    const Layered m{glm::dvec3(a), roughness, coat, subsurface};
                    const double layer = hemisphere(
                        [&](const glm::dvec3& l) {
                            return l.z > 0.0 ? coatedLayerCos(m.albedo, coat, subsurface, l.z, nv) : glm::dvec3(0.0);
                        },
                        4000, 1).g;
                    const double highlight = hemisphere(
                        [&](const glm::dvec3& l) {
                            return glm::dvec3(shading::cookTorrance(kUp, around(kUp, nv, 0.0), l, roughness, 1.0, coat));
                        },
                        400, 192).g;
                    // A black layer leaves the highlight alone.
                    const double alone = receiverDirectionalAlbedo(glm::dvec3(0.0), roughness, coat, false, nv).g;
                    const double quadrature = receiverDirectionalAlbedo(m.albedo, roughness, coat, subsurface, nv).g - alone;
                    const std::string what = fmt::format("roughness {} coat {} subsurface {} albedo {} n.v {}", roughness,
                                                         coat, subsurface, a, nv);
                    EXPECT_NEAR(quadrature, layer, 2e-3 * std::max(layer, 0.05)) << what;
                    EXPECT_NEAR(alone, highlight, 0.02) << what;  // widest for a sharp lobe seen grazing
                }
}

// ---------------------------------------------------------------------------------------------
// The shaders' forms against the C++ ones (tests/shaders/layered_probe.comp)

using test::VulkanTest;

TEST_F(VulkanTest, LayeredReceiversOnTheDeviceMatchTheirDoublePrecisionForms) {
    constexpr int kSamples = 2048;
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<std::array<float, 16>> inputs;
    for (int i = 0; i < kSamples; ++i) {
        const glm::dvec3 n = around(kUp, 2.0 * u(rng) - 1.0, 2.0 * kPi * u(rng));
        const glm::dvec3 v = around(n, i % 7 == 0 ? -0.5 * u(rng) : 0.02 + 0.98 * u(rng), 2.0 * kPi * u(rng));
        const glm::dvec3 l = around(n, i % 11 == 0 ? -0.5 * u(rng) : 0.02 + 0.98 * u(rng), 2.0 * kPi * u(rng));
        const double coat = i % 5 == 0 ? 0.0 : 1.1 + 1.9 * u(rng), subsurface = i % 2, roughness = 0.1 + 0.9 * u(rng);
        const double values[16] = {n.x, n.y, n.z, coat, v.x, v.y, v.z, subsurface, l.x, l.y, l.z, roughness,
                                   0.02 + 0.98 * u(rng), u(rng), u(rng), 0.0};
        std::array<float, 16> in;
        for (int j = 0; j < 16; ++j) in[std::size_t(j)] = float(values[j]);
        inputs.push_back(in);
    }
    SweepLayout layout(context());
    vk::PipelineCache cache(context(), layout.pipelineLayout());
    vk::CommandStream stream(context(), "layered probe commands");
    const VkBufferUsageFlags usage =
        VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT;
    vk::Buffer inBuffer(context(), sizeof(float) * 16 * kSamples, usage, vk::MemoryUse::DeviceLocal, "layered probe input");
    vk::Buffer outBuffer(context(), sizeof(float) * 8 * kSamples, usage, vk::MemoryUse::DeviceLocal, "layered probe output");
    vk::upload(stream, inBuffer, inputs.data(), inBuffer.size());
    layout.bind(gpu::BINDING_LIGHT_RAYS, inBuffer);
    layout.bind(gpu::BINDING_VIEW_RECORDS, outBuffer);
    vk::Recorder rec(stream.begin());
    rec.bindDescriptorSet(layout.pipelineLayout(), layout.set());
    rec.bindPipeline(cache.get(CAUSTICA_SHADER(layered_probe)));
    rec.dispatchCovering(kSamples, 1, 64, 1);
    stream.submit();
    std::vector<float> gpu(8 * std::size_t(kSamples));
    vk::download(stream, outBuffer, gpu.data(), gpu.size() * sizeof(float));

    int failures = 0, coated = 0;
    double worst = 0.0;
    for (int i = 0; i < kSamples; ++i) {
        const auto& x = inputs[std::size_t(i)];
        const glm::dvec3 n(x[0], x[1], x[2]), v(x[4], x[5], x[6]), l(x[8], x[9], x[10]), albedo(x[12], x[13], x[14]);
        const double coat = x[3], roughness = x[11];
        const bool subsurface = x[7] > 0.5;
        const glm::dvec3 f = receiverLayeredBrdfCos(albedo, 1.0, roughness, coat, subsurface, n, v, l);
        const glm::dvec3 e = receiverDirectionalAlbedo(albedo, roughness, coat, subsurface, glm::dot(n, v));
        coated += coat > 1.0;
        for (int c = 0; c < 3; ++c) {
            const double want[2] = {f[c], e[c]};
            for (int k = 0; k < 2; ++k) {
                const double got = gpu[std::size_t(i) * 8 + std::size_t(4 * k + c)];
                // Float against double: a relative 1e-4 (the highlight's peak at roughness 0.1 is
                // the most sensitive) and an absolute 1e-5 near the horizon.
                const double error = std::abs(got - want[k]), tol = 1e-4 * std::abs(want[k]) + 1e-5;
                worst = std::max(worst, error / tol);
                if (!(error <= tol) && ++failures <= 10)
                    ADD_FAILURE() << fmt::format("sample {} {}[{}]: device {:.9g}, double {:.9g} (coat {} subsurface {})", i,
                                                 k == 0 ? "receiverLayeredBrdfCos" : "receiverDirectionalAlbedo", c, got,
                                                 want[k], coat, subsurface);
            }
        }
    }
    EXPECT_EQ(failures, 0);
    EXPECT_GT(coated, kSamples / 2);
    std::printf("[layered] %d samples on the device, %d coated: worst error / tolerance %.2g\n", kSamples, coated, worst);
}

// ---------------------------------------------------------------------------------------------
// The sweep and the reference on a lit coated floor

// A floor of material `material` lit at 30 degrees from the normal, seen from above at an angle,
// the light's mirror direction outside the view; no environment (or radiance `env`, no light).
std::string coatedFloor(const std::string& material, double env = 0.0, double irradiance = 2.0) {
    return fmt::format(R"(
render {{ width 64 height 48 slices 16 }}
camera {{ eye 0 3 1.2  target 0 0 0  up 0 1 0  fov 30 }}
light {{ direction 0 -0.8660254 -0.5  irradiance {} {} {} }}
environment {{ radiance {} {} {} }}
bounds {{ min -1.5 -0.1 -1.5  max 1.5 0.5 1.5 }}
material floor {{ {} }}
object floor {{ material floor  plane {{ point 0 0 0  normal 0 1 0 }} }}
)",
                       irradiance, irradiance, irradiance, env, env, env, material);
}

class LayeredRender : public test::RenderTest {};

struct FloorCase {
    const char* name;
    const char* material;
    glm::dvec3 albedo;
    double roughness, coat;
    bool subsurface;
};
const FloorCase kFloors[] = {{"Plastic", "albedo 0.7 0.05 0.05  coat 1.5", {0.7, 0.05, 0.05}, 0.3, 1.5, false},
                             {"Wax", "albedo 0.9 0.8 0.6  subsurface 1  coat 1.4", {0.9, 0.8, 0.6}, 0.3, 1.4, true}};

// Every pixel of the floor against irradiance x the C++ BRDF for its view direction, as the
// Lambertian floor's test (test_render_physics.cpp, LightAngle) does; then the same floor under a
// constant environment alone against the directional albedo.
TEST_F(LayeredRender, CoatedFloorRendersAtItsBrdf) {
    const glm::dvec3 up(0, 1, 0), toLight = glm::normalize(glm::dvec3(0, 0.8660254, 0.5));
    for (const FloorCase& c : kFloors) {
        for (int mode = 0; mode < 3; ++mode) {
            // 0: the light deposited on the receiver (view_finish.comp); 1: looked up on the plane
            // before it (view_answer.comp, render { deposits 0 }); 2: the environment alone.
            const bool environment = mode == 2;
            Scene scene = parseScene(coatedFloor(c.material, environment ? 0.5 : 0.0, environment ? 0.0 : 2.0), "floor.scene");
            scene.render.deposits = mode != 1;
            const RenderResult r = renderer().render(scene);
            const ImageRGBA& img = r.image;
            int checked = 0;
            double worst = 0.0;
            for (int y = 4; y < img.height - 4; ++y)
                for (int x = 4; x < img.width - 4; ++x) {
                    const glm::dvec3 v = -test::pixelRay(scene, x, y).dir;
                    const glm::dvec3 want =
                        environment ? 0.5 * receiverDirectionalAlbedo(c.albedo, c.roughness, c.coat, c.subsurface, glm::dot(up, v))
                                    : 2.0 * receiverLayeredBrdfCos(c.albedo, 1.0, c.roughness, c.coat, c.subsurface, up, v, toLight);
                    for (int k = 0; k < 3; ++k) {
                        EXPECT_NEAR(img.at(x, y)[k], want[k], 0.02 * want[k] + 1e-4)
                            << c.name << (environment ? " environment" : " light") << " at " << x << "," << y << "[" << k << "]";
                        worst = std::max(worst, std::abs(img.at(x, y)[k] - want[k]) / want[k]);
                    }
                    ++checked;
                }
            EXPECT_GT(checked, 1500);
            // Not the uncoated floor: the coat takes its share (the test can tell).
            const double lambert = environment ? 0.5 * c.albedo.r : 2.0 * c.albedo.r / kPi * glm::dot(up, toLight);
            EXPECT_GT(std::abs(img.at(img.width / 2, img.height / 2)[0] - lambert), 0.05 * lambert) << c.name;
            std::printf("[layered] %s floor%s: worst relative error %.2g over %d pixels\n", c.name,
                        environment ? " under the environment" : mode == 1 ? " under the light, looked up" : " under the light",
                        worst, checked);
        }
    }
}

// The reference (next-event estimation to the light, the BRDF sampled for the rest) on the same
// floors: each pixel within its noise of the C++ BRDF, the mean within 1% of the sweep's.
TEST_F(LayeredRender, ReferenceAgreesWithTheSweep) {
    const glm::dvec3 up(0, 1, 0), toLight = glm::normalize(glm::dvec3(0, 0.8660254, 0.5));
    for (const FloorCase& c : kFloors) {
        Scene scene = parseScene(coatedFloor(c.material), "floor.scene");
        scene.render.width = 48;
        scene.render.height = 32;
        ReferenceOptions options;
        options.spp = 4;
        const ImageRGBA ref = referenceRenderer().render(scene, options);
        const ImageRGBA sweep = renderer().render(scene).image;
        double sumRef = 0.0, sumSweep = 0.0;
        for (int y = 2; y < ref.height - 2; ++y)
            for (int x = 2; x < ref.width - 2; ++x) {
                const glm::dvec3 v = -test::pixelRay(scene, x, y).dir;
                const double want = 2.0 * receiverLayeredBrdfCos(c.albedo, 1.0, c.roughness, c.coat, c.subsurface, up, v, toLight).r;
                EXPECT_NEAR(ref.at(x, y)[0], want, 0.03 * want) << c.name << " at " << x << "," << y;
                sumRef += ref.at(x, y)[0];
                sumSweep += sweep.at(x, y)[0];
            }
        EXPECT_NEAR(sumRef, sumSweep, 0.01 * sumSweep) << c.name;
        std::printf("[layered] %s floor: reference mean / sweep mean %.4f\n", c.name, sumRef / sumSweep);
    }
}

// Under a constant environment alone the reference's light comes from the BRDF's samples
// (sampleReceiver: Schlick's lobe with s = roughness^2 for the coat, weighted by the layered BRDF):
// its mean within 2% of the directional albedo's, as the sweep renders it.
TEST_F(LayeredRender, ReferenceSamplesTheCoatedBrdfUnderTheEnvironment) {
    for (const FloorCase& c : kFloors) {
        Scene scene = parseScene(coatedFloor(c.material, 0.5, 0.0), "floor.scene");
        scene.render.width = 32;
        scene.render.height = 24;
        ReferenceOptions options;
        options.spp = 64;
        const ImageRGBA ref = referenceRenderer().render(scene, options);
        const ImageRGBA sweep = renderer().render(scene).image;
        double sumRef = 0.0, sumSweep = 0.0;
        for (int y = 2; y < ref.height - 2; ++y)
            for (int x = 2; x < ref.width - 2; ++x) {
                sumRef += ref.at(x, y)[0];
                sumSweep += sweep.at(x, y)[0];
            }
        EXPECT_NEAR(sumRef, sumSweep, 0.02 * sumSweep) << c.name;
        std::printf("[layered] %s floor under the environment: reference mean / sweep mean %.4f\n", c.name, sumRef / sumSweep);
    }
}

// ---------------------------------------------------------------------------------------------
// The scene language

using Lines = std::vector<std::string>;
Lines diagnostics(const std::string& text) {
    Lines out;
    for (auto& d : parseSceneText(text, "t.scene").diagnostics) out.push_back(d.str());
    return out;
}
std::string withMaterial(const std::string& body) {
    return "light { direction 0 -1 -1 irradiance 1 1 1 }\nmaterial m { " + body +
           " }\nobject o { material m sphere { center 0 0 0 radius 1 } }\n";
}

TEST(LayeredLanguage, CoatAndSubsurfaceReachTheModel) {
    const Scene plastic = parseScene(withMaterial("albedo 0.7 0.05 0.05  coat 1.5"), "t.scene");
    EXPECT_EQ(plastic.materials[0].coat, 1.5);
    EXPECT_FALSE(plastic.materials[0].subsurface);
    const Scene wax = parseScene(withMaterial("albedo 0.9 0.8 0.6  subsurface 1  coat 1.4  roughness 0.5"), "t.scene");
    EXPECT_EQ(wax.materials[0].coat, 1.4);
    EXPECT_TRUE(wax.materials[0].subsurface);
    const Scene plain = parseScene(withMaterial("albedo 0.5 0.5 0.5"), "t.scene");
    EXPECT_EQ(plain.materials[0].coat, 0.0);
    EXPECT_FALSE(plain.materials[0].subsurface);
    EXPECT_TRUE(parseSceneText(withMaterial("coat 1.4 subsurface 0"), "t.scene").diagnostics.empty());
    // Packed into the material's former pad floats.
    const PackedScene packed = packScene(wax);
    EXPECT_EQ(packed.materials[0].coat, 1.4f);
    EXPECT_EQ(packed.materials[0].subsurface, 1.0f);
    EXPECT_EQ(packScene(plain).materials[0].coat, 0.0f);
    // A model built in code is checked as a file's is (scene_check.cpp).
    Scene bad = wax;
    bad.materials[0].coat = 4.0;
    EXPECT_THROW(packScene(bad), std::invalid_argument);
    bad.materials[0].coat = 0.0;
    EXPECT_THROW(packScene(bad), std::invalid_argument);  // subsurface without a coat
    bad = plastic;
    bad.materials[0].transparent = true;
    EXPECT_THROW(packScene(bad), std::invalid_argument);  // a coat on glass
}

TEST(LayeredLanguage, BadKeysAreLocatedErrors) {
    EXPECT_EQ(diagnostics(withMaterial("coat 1")), Lines{"t.scene:2:19: error: 'coat' must be in (1, 3], got 1"});
    EXPECT_EQ(diagnostics(withMaterial("coat 3.5")), Lines{"t.scene:2:19: error: 'coat' must be in (1, 3], got 3.5"});
    EXPECT_EQ(diagnostics(withMaterial("ior 1.5 coat 1.5")),
              Lines{"t.scene:2:22: error: parameter 'coat' is not used by a transparent material (one with 'ior')"});
    EXPECT_EQ(diagnostics(withMaterial("ior 1.5 subsurface 1")),
              Lines{"t.scene:2:22: error: parameter 'subsurface' is not used by a transparent material (one with 'ior')"});
    EXPECT_EQ(diagnostics(withMaterial("subsurface 1")),
              Lines{"t.scene:2:14: error: 'subsurface 1' needs a coat over the medium: add 'coat N' (1 < N <= 3, e.g. coat "
                    "1.4 for wax)"});
    EXPECT_EQ(diagnostics(withMaterial("coat 1.4 subsurface 2")),
              Lines{"t.scene:2:34: error: 'subsurface' must be 0 or 1, got 2"});
    EXPECT_EQ(diagnostics(withMaterial("schlick 0.5 coat 1.4")),
              Lines{"t.scene:2:14: error: parameter 'schlick' is not used by a coated material (one with 'coat': its "
                    "highlight is the coat's, of 'roughness')"});
}

TEST(LayeredLanguage, FormatKeepsTheKeysAndOverridesSetThem) {
    const std::string text = withMaterial("subsurface 1  coat 1.4  albedo 0.9 0.8 0.6");
    const std::string formatted = formatSceneText(text, "t.scene");
    EXPECT_NE(formatted.find("coat 1.4"), std::string::npos) << formatted;
    EXPECT_NE(formatted.find("subsurface 1"), std::string::npos) << formatted;
    EXPECT_LT(formatted.find("coat 1.4"), formatted.find("subsurface 1")) << formatted;
    const Scene again = parseScene(formatted, "t.scene");
    EXPECT_EQ(again.materials[0].coat, 1.4);
    EXPECT_TRUE(again.materials[0].subsurface);
    // --set material.NAME.coat / .subsurface
    const LoadResult set = parseSceneText(withMaterial("albedo 0.5 0.5 0.5"), "t.scene",
                                          {setArgument("material.m.coat=2"), setArgument("material.m.subsurface=1")});
    ASSERT_TRUE(set.diagnostics.empty()) << set.diagnostics[0].str();
    ASSERT_TRUE(set.ok());
    EXPECT_EQ(set.scene->materials[0].coat, 2.0);
    EXPECT_TRUE(set.scene->materials[0].subsurface);
}

}  // namespace
