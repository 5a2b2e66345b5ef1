// The features derived from each sample scene, the specialization constants they give, and a
// smoke test that `caustica bench` writes its JSON (no timing is asserted).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include <caustica/dsl/parser.hpp>
#include <caustica/features.hpp>
#include <caustica/vk/pipeline.hpp>
#include <caustica_shared.h>

using namespace caustica;

namespace {

SceneFeatures sampleFeatures(const std::string& name) {
    return deriveFeatures(loadScene(std::string(CAUSTICA_SOURCE_DIR) + "/samples/" + name + ".scene"));
}

}  // namespace

TEST(Features, Fig4GlassEllipsoidOnAFloor) {
    const SceneFeatures f = sampleFeatures("fig4-ellipsoid");
    ASSERT_EQ(f.objects.size(), 2u);
    EXPECT_EQ(f.maxPerturbations, 0);
    EXPECT_EQ(f.totalPerturbations, 0);
    EXPECT_FALSE(f.csg());
    EXPECT_TRUE(f.hasTransparent);
    EXPECT_TRUE(f.hasRefraction);
    EXPECT_TRUE(f.hasAbsorption);
    EXPECT_TRUE(f.hasOpaque);
    EXPECT_EQ(f.lights, 1);
    EXPECT_TRUE(f.environment);
    EXPECT_TRUE(f.boundsGiven);
    EXPECT_TRUE(f.clipped);  // the floor is a plane
    EXPECT_EQ(f.objects[0].name, "lens");
    EXPECT_TRUE(f.objects[0].transparent && f.objects[0].changesIndex && f.objects[0].absorbs);
    EXPECT_FALSE(f.objects[0].unbounded);
    EXPECT_EQ(f.objects[1].name, "floor");
    EXPECT_FALSE(f.objects[1].transparent);
    EXPECT_TRUE(f.objects[1].unbounded);
}

TEST(Features, Fig5ThreePerturbationsOnOneShape) {
    const SceneFeatures f = sampleFeatures("fig5-perturbed");
    ASSERT_EQ(f.objects.size(), 2u);
    EXPECT_EQ(f.maxPerturbations, 3);
    EXPECT_EQ(f.totalPerturbations, 3);
    EXPECT_EQ(f.objects[0].name, "blob");
    EXPECT_EQ(f.objects[0].shapes, 1);
    EXPECT_EQ(f.objects[0].maxPerturbations, 3);
    EXPECT_EQ(f.objects[1].maxPerturbations, 0);
    EXPECT_FALSE(f.csg());
    EXPECT_TRUE(f.hasRefraction);
    EXPECT_TRUE(f.hasAbsorption);
    EXPECT_EQ(f.lights, 1);
}

TEST(Features, Fig6SubtractIntersectAndAbsorbingLiquid) {
    const SceneFeatures f = sampleFeatures("fig6-vessel");
    ASSERT_EQ(f.objects.size(), 3u);
    EXPECT_EQ(f.maxPerturbations, 0);
    EXPECT_TRUE(f.hasSubtract);
    EXPECT_TRUE(f.hasIntersect);
    EXPECT_FALSE(f.hasUnion);
    EXPECT_TRUE(f.csg());
    EXPECT_TRUE(f.objects[0].hasSubtract && !f.objects[0].hasIntersect);
    EXPECT_EQ(f.objects[0].shapes, 3);
    EXPECT_TRUE(f.objects[1].hasIntersect && !f.objects[1].hasSubtract);
    EXPECT_FALSE(f.objects[2].csg());
    EXPECT_TRUE(f.hasTransparent);
    EXPECT_TRUE(f.hasRefraction);
    EXPECT_TRUE(f.hasAbsorption);
    EXPECT_TRUE(f.objects[1].absorbs);
    EXPECT_EQ(f.lights, 1);
}

TEST(Features, IndexOneAndNoAbsorptionAreNoFeatures) {
    const Scene s = parseScene(R"(
light { direction 0 -1 0  irradiance 1 1 1 }
light { direction 0.2 -1 0  irradiance 1 1 1 }
light { direction -0.2 -1 0  irradiance 1 1 1 }
material clear { ior 1 }
material white { albedo 1 1 1 }
object a { material clear  union { sphere { center 0 0 0 radius 0.5 } } }
object b { material white  sphere { center 1 0 0 radius 0.2 } }
)",
                               "t.scene");
    const SceneFeatures f = deriveFeatures(s);
    EXPECT_TRUE(f.hasTransparent);
    EXPECT_FALSE(f.hasRefraction);
    EXPECT_FALSE(f.hasAbsorption);
    EXPECT_FALSE(f.csg());  // a tree of one child packs as that child
    EXPECT_FALSE(f.environment);
    EXPECT_FALSE(f.boundsGiven);
    EXPECT_FALSE(f.clipped);
    EXPECT_EQ(f.lights, 3);
}

TEST(Features, SpecializationConstantsFromFeatures) {
    SceneFeatures f;
    f.maxPerturbations = 3;
    f.hasSubtract = true;
    f.hasTransparent = true;
    f.lights = 2;
    vk::SpecConstants expected;
    expected.set(gpu::SPEC_MAX_PERTURBATIONS, 3u)
        .set(gpu::SPEC_HAS_CSG, true)
        .set(gpu::SPEC_HAS_TRANSPARENT, true)
        .set(gpu::SPEC_HAS_REFRACTION, false)
        .set(gpu::SPEC_HAS_ABSORPTION, false)
        .set(gpu::SPEC_LIGHT_COUNT, 2u)
        .set(gpu::SPEC_HAS_MESHES, false)
        .set(gpu::SPEC_HAS_COATED, false)
        .set(gpu::SPEC_HAS_METAL, false)
        .set(gpu::SPEC_HAS_SCATTERING, false)
        .set(gpu::SPEC_HAS_EMISSION, false)
        .set(gpu::SPEC_HAS_TRANSFER, false);
    EXPECT_EQ(specializationConstants(f).key(), expected.key());
    f.meshTriangles = 2;  // a scene with meshes keeps their code
    expected.set(gpu::SPEC_HAS_MESHES, true);
    EXPECT_EQ(specializationConstants(f).key(), expected.key());
    f.hasCoated = true;  // and one with coated receivers the layered shading
    expected.set(gpu::SPEC_HAS_COATED, true);
    EXPECT_EQ(specializationConstants(f).key(), expected.key());
    f.hasMetal = true;  // and one with metal mirrors their reflections
    expected.set(gpu::SPEC_HAS_METAL, true);
    EXPECT_EQ(specializationConstants(f).key(), expected.key());
    f.hasScattering = true;  // a scattering medium its in-scattering and extinction
    expected.set(gpu::SPEC_HAS_SCATTERING, true);
    EXPECT_EQ(specializationConstants(f).key(), expected.key());
    f.hasEmission = true;  // an emitting one its emission
    expected.set(gpu::SPEC_HAS_EMISSION, true);
    EXPECT_EQ(specializationConstants(f).key(), expected.key());
    // The clear-glass samples compile the media out.
    for (const char* name : {"fig4-ellipsoid", "fig5-perturbed", "fig6-vessel"}) {
        EXPECT_FALSE(sampleFeatures(name).hasScattering) << name;
        EXPECT_FALSE(sampleFeatures(name).hasEmission) << name;
    }
    f.hasTransfer = true;  // and one with transfer functions their evaluation and the graded march
    expected.set(gpu::SPEC_HAS_TRANSFER, true);
    EXPECT_EQ(specializationConstants(f).key(), expected.key());
    // Fig. 4 and Fig. 6 differ (tree operations), so their pipelines are cached apart.
    EXPECT_NE(specializationConstants(sampleFeatures("fig4-ellipsoid")).key(),
              specializationConstants(sampleFeatures("fig6-vessel")).key());
}

namespace {

// `caustica bench ARGUMENTS --json DIR/bench.json` run in the source tree; its JSON, or null when
// the run failed (the failure recorded). DIR is a fresh folder under the temporary one.
nlohmann::json benchJson(const std::string& name, const std::string& arguments, std::filesystem::path* dirOut = nullptr) {
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / name;
    std::filesystem::create_directories(dir);
    const std::filesystem::path json = dir / "bench.json";
    std::filesystem::remove(json);
    if (dirOut) *dirOut = dir;
    const std::string command = std::string("cd '") + CAUSTICA_SOURCE_DIR + "' && '" + CAUSTICA_BINARY + "' bench " +
                                arguments + " --json '" + json.string() + "' > /dev/null 2>&1";
    const int status = std::system(command.c_str());
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << command;
    std::ifstream in(json);
    EXPECT_TRUE(in) << json;
    return in ? nlohmann::json::parse(in) : nlohmann::json();
}

}  // namespace

TEST(BenchCli, QuickRunWritesJson) {
    std::filesystem::path dir;
    const std::string csv = (std::filesystem::temp_directory_path() / "caustica_bench_test" / "bench.csv").string();
    const nlohmann::json j = benchJson("caustica_bench_test",
                                       "samples/fig4-ellipsoid.scene --quick --sizes 32x24 --slices 8 --runs 1 "
                                       "--warmup 0 --compare-general --csv '" + csv + "'",
                                       &dir);
    ASSERT_FALSE(j.is_null());
    EXPECT_TRUE(j.at("device").is_string());
    ASSERT_EQ(j.at("results").size(), 2u);
    for (const auto& r : j.at("results")) {
        EXPECT_EQ(r.at("scene"), "fig4-ellipsoid");
        EXPECT_EQ(r.at("width"), 32);
        EXPECT_EQ(r.at("height"), 24);
        EXPECT_EQ(r.at("slices"), 8);
        for (const char* key : {"light_ms", "view_ms", "gpu_ms", "wall_ms"})
            for (const char* s : {"median", "min", "max"}) EXPECT_TRUE(r.at(key).at(s).is_number()) << key << s;
        EXPECT_GT(r.at("wall_ms").at("median").get<double>(), 0.0);
        EXPECT_TRUE(r.at("ratio").is_number());
        // The sweep's named sections, each with its dispatches (their sum is the render's).
        ASSERT_EQ(r.at("sections").size(), 7u);
        EXPECT_EQ(r["sections"][0].at("name"), "light start");
        EXPECT_EQ(r["sections"][2].at("name"), "light classify");
        EXPECT_EQ(r["sections"][6].at("name"), "view finish");
        EXPECT_EQ(r["sections"][6].at("dispatches"), 1);
        for (const auto& sec : r.at("sections")) EXPECT_TRUE(sec.at("ms").at("median").is_number()) << sec.at("name");
    }
    EXPECT_EQ(j["results"][0]["mode"], "general");
    EXPECT_EQ(j["results"][1]["mode"], "specialized");
    EXPECT_TRUE(std::filesystem::file_size(dir / "bench.csv") > 0);
}

// Without scenes, bench measures the paper's figures only (samples/fig*.scene), not the whole
// gallery (which would take half an hour at its sizes on a CPU).
TEST(BenchCli, DefaultsToThePapersFigures) {
    const nlohmann::json j = benchJson("caustica_bench_default_test", "--sizes 16x12 --slices 2 --runs 1 --warmup 0");
    ASSERT_FALSE(j.is_null());
    std::vector<std::string> scenes;
    for (const auto& r : j.at("results")) scenes.push_back(r.at("scene"));
    std::vector<std::string> figures;
    for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(CAUSTICA_SOURCE_DIR) / "samples"))
        if (e.path().extension() == ".scene" && e.path().stem().string().starts_with("fig"))
            figures.push_back(e.path().stem().string());
    std::sort(scenes.begin(), scenes.end());
    std::sort(figures.begin(), figures.end());
    ASSERT_GE(figures.size(), 3u);
    EXPECT_EQ(scenes, figures);
}
