// Plumbing of the Vulkan engine: context, errors, dispatch and readback, specialization
// constants, the pipeline cache, staged transfers, resource checks, and a tiny sweep.
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <cstring>
#include <filesystem>
#include <vector>

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <caustica/dsl/parser.hpp>
#include <caustica/image.hpp>
#include <caustica/bindings.hpp>
#include <caustica/renderer.hpp>
#include <caustica/vk/commands.hpp>
#include <caustica/vk/pipeline.hpp>
#include <caustica/test_shaders/selftest_fill.h>
#include <caustica_shared.h>

#include "vk_test.hpp"

namespace caustica {
namespace {

using test::VulkanTest;

// ---------------------------------------------------------------------------------------------
// Errors

VkResult fails(VkResult r) { return r; }

TEST(VulkanError, ResultNames) {
    EXPECT_EQ(vk::resultName(VK_SUCCESS), "VK_SUCCESS");
    EXPECT_EQ(vk::resultName(VK_ERROR_DEVICE_LOST), "VK_ERROR_DEVICE_LOST");
    EXPECT_EQ(vk::resultName(VK_ERROR_OUT_OF_DEVICE_MEMORY), "VK_ERROR_OUT_OF_DEVICE_MEMORY");
    EXPECT_EQ(vk::resultName(VK_TIMEOUT), "VK_TIMEOUT");
    EXPECT_EQ(vk::resultName(static_cast<VkResult>(-424242)), "VkResult(-424242)");
}

TEST(VulkanError, VkCheckCarriesExpressionFileLineAndName) {
    int line = 0;
    try {
        line = __LINE__ + 1;
        VK_CHECK(fails(VK_ERROR_OUT_OF_DEVICE_MEMORY));
        FAIL() << "VK_CHECK did not throw";
    } catch (const vk::VulkanError& e) {
        EXPECT_EQ(e.result(), VK_ERROR_OUT_OF_DEVICE_MEMORY);
        EXPECT_EQ(e.expression(), "fails(VK_ERROR_OUT_OF_DEVICE_MEMORY)");
        EXPECT_EQ(e.line(), line);
        EXPECT_NE(e.file().find("test_vulkan.cpp"), std::string::npos);
        const std::string what = e.what();
        EXPECT_NE(what.find("fails(VK_ERROR_OUT_OF_DEVICE_MEMORY) failed with VK_ERROR_OUT_OF_DEVICE_MEMORY"),
                  std::string::npos)
            << what;
        EXPECT_NE(what.find("test_vulkan.cpp:" + std::to_string(line)), std::string::npos) << what;
        EXPECT_FALSE(e.deviceLost());
    }
    EXPECT_NO_THROW(VK_CHECK(fails(VK_SUCCESS)));
    // Positive codes are not success either: a fence wait that times out must not pass.
    EXPECT_THROW(VK_CHECK(fails(VK_TIMEOUT)), vk::VulkanError);
}

TEST(VulkanError, DeviceLostSaysSo) {
    try {
        VK_CHECK(fails(VK_ERROR_DEVICE_LOST));
        FAIL();
    } catch (const vk::VulkanError& e) {
        EXPECT_TRUE(e.deviceLost());
        EXPECT_NE(std::string(e.what()).find("device was lost"), std::string::npos) << e.what();
    }
}

// ---------------------------------------------------------------------------------------------
// Context

TEST_F(VulkanTest, ContextHasValidationAndTheFeaturesTheSweepNeeds) {
    EXPECT_TRUE(context().validationEnabled());
    EXPECT_TRUE(context().synchronizationValidationEnabled());
    EXPECT_TRUE(context().deviceInfo().suitable);
    EXPECT_GE(context().properties().apiVersion, VK_API_VERSION_1_3);
    EXPECT_NE(context().device(), VK_NULL_HANDLE);
    EXPECT_NE(context().queue(), VK_NULL_HANDLE);
    EXPECT_GT(context().maxMemoryAllocationSize(), 0u);
    if (context().timestampsSupported()) {
        EXPECT_GT(context().timestampPeriodNs(), 0.0);
    }
}

TEST_F(VulkanTest, ListDevicesFindsTheContextsDevice) {
    auto devices = vk::listDevices();
    ASSERT_FALSE(devices.empty());
    bool found = false;
    for (auto& d : devices) found |= d.name == context().deviceInfo().name;
    EXPECT_TRUE(found);
    EXPECT_NE(vk::describe(devices[0]).find(devices[0].name), std::string::npos);
}

TEST_F(VulkanTest, UnknownDeviceNameListsTheDevices) {
    vk::ContextOptions options;
    options.device = "no-such-device-anywhere";
    try {
        vk::Context other(options);
        FAIL() << "a device was found";
    } catch (const vk::DeviceSelectionError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("no-such-device-anywhere"), std::string::npos) << what;
        EXPECT_NE(what.find(context().deviceInfo().name), std::string::npos) << what;
    }
    options.device = "999";
    EXPECT_THROW(vk::Context{options}, vk::DeviceSelectionError);
}

// ---------------------------------------------------------------------------------------------
// Dispatch and readback with tests/shaders/selftest_fill.comp

struct FillRig {
    static constexpr std::uint32_t W = 13, H = 7, Layers = 4;  // not multiples of the workgroup
    vk::Context& ctx;
    SweepLayout layout;
    vk::PipelineCache cache;
    vk::CommandStream stream;
    vk::Image target, layers;
    vk::Buffer values;

    explicit FillRig(vk::Context& c)
        : ctx(c),
          layout(c),
          cache(c, layout.pipelineLayout()),
          stream(c, "selftest commands"),
          target(c, W, H, 1, false, "selftest target"),
          layers(c, W, H, Layers, true, "selftest layers"),
          values(c, W * H * 16, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                 vk::MemoryUse::DeviceLocal, "selftest values") {
        layout.bind(gpu::BINDING_SHAPES, values);
        layout.bind(gpu::BINDING_LIGHT_INTENSITY, layers);
        layout.bind(gpu::BINDING_VIEW_RADIANCE, target);
    }

    // Runs the fill once with {plane, light} and waits.
    vk::Recorder fill(VkPipeline pipeline, std::uint32_t plane, std::uint32_t light) {
        vk::Recorder rec(stream.begin());
        const VkImage images[] = {target.get(), layers.get()};
        rec.imagesToGeneral(images);
        rec.bindDescriptorSet(layout.pipelineLayout(), layout.set());
        rec.bindPipeline(pipeline);
        gpu::SweepPush push{plane, light, 0, 0};
        rec.push(layout.pipelineLayout(), &push, sizeof push);
        rec.dispatchCovering(W, H, gpu::WORKGROUP_X, gpu::WORKGROUP_Y);
        stream.submit();
        return rec;
    }

    std::vector<float> readValues() {
        std::vector<float> out(W * H * 4);
        vk::download(stream, values, out.data(), out.size() * sizeof(float));
        return out;
    }
};

void expectPattern(const std::vector<float>& texels, float scale, float offset, float plane, float light, float add) {
    ASSERT_EQ(texels.size(), std::size_t(FillRig::W * FillRig::H * 4));
    for (std::uint32_t y = 0; y < FillRig::H; ++y)
        for (std::uint32_t x = 0; x < FillRig::W; ++x) {
            const float* t = &texels[(y * FillRig::W + x) * 4];
            const float want[4] = {float(x), float(y), plane, light};
            for (int c = 0; c < 4; ++c)
                ASSERT_FLOAT_EQ(t[c], want[c] * scale + offset + add) << "texel " << x << "," << y << " channel " << c;
        }
}

TEST_F(VulkanTest, FillWritesKnownValuesIntoImagesAndBuffer) {
    FillRig rig(context());
    VkPipeline pipeline = rig.cache.get(CAUSTICA_SHADER(selftest_fill));
    vk::Recorder rec = rig.fill(pipeline, 3, 2);
    EXPECT_EQ(rec.dispatches(), 1u);
    EXPECT_EQ(rec.barriers(), 1u);

    expectPattern(vk::downloadImage(rig.stream, rig.target), 1.0f, 0.0f, 3, 2, 0.0f);
    expectPattern(vk::downloadImage(rig.stream, rig.layers, 2), 1.0f, 0.0f, 3, 2, 1000.0f);
    expectPattern(rig.readValues(), 1.0f, 0.0f, 3, 2, 0.5f);
}

TEST_F(VulkanTest, SpecializationConstantsChangeTheOutput) {
    FillRig rig(context());
    vk::SpecConstants constants;
    constants.set(0, 2.0f).set(1, std::uint32_t(5));
    VkPipeline pipeline = rig.cache.get(CAUSTICA_SHADER(selftest_fill), constants);
    rig.fill(pipeline, 1, 0);
    expectPattern(vk::downloadImage(rig.stream, rig.target), 2.0f, 5.0f, 1, 0, 0.0f);
    expectPattern(rig.readValues(), 2.0f, 5.0f, 1, 0, 0.5f);
}

TEST_F(VulkanTest, PipelineCacheReturnsTheSamePipelineForTheSameConstants) {
    SweepLayout layout(context());
    vk::PipelineCache cache(context(), layout.pipelineLayout());
    const auto shader = CAUSTICA_SHADER(selftest_fill);
    VkPipeline plain = cache.get(shader);
    EXPECT_EQ(cache.get(shader), plain);
    EXPECT_EQ(cache.created(), 1u);

    vk::SpecConstants a, b, c;
    a.set(0, 2.0f).set(1, std::uint32_t(5));
    b.set(1, std::uint32_t(5)).set(0, 2.0f);  // same values, other order
    c.set(0, 3.0f);
    VkPipeline pa = cache.get(shader, a);
    EXPECT_NE(pa, plain);
    EXPECT_EQ(cache.get(shader, b), pa);
    EXPECT_EQ(a.key(), b.key());
    VkPipeline pc = cache.get(shader, c);
    EXPECT_NE(pc, pa);
    EXPECT_NE(pc, plain);
    EXPECT_EQ(cache.created(), 3u);
    EXPECT_EQ(cache.size(), 3u);
}

TEST_F(VulkanTest, ALayoutBindsOnlyWhatItsTableRowHolds) {
    SweepLayout sweep(context());
    vk::Image flat(context(), 4, 4, 1, false, "flat image");
    vk::Image layered(context(), 4, 4, 2, true, "layered image");
    vk::Buffer buffer(context(), 64, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
                      vk::MemoryUse::DeviceLocal, "buffer");
    EXPECT_NO_THROW(sweep.bind(gpu::BINDING_SHAPES, buffer));
    EXPECT_NO_THROW(sweep.bind(gpu::BINDING_FRAME, buffer));
    EXPECT_NO_THROW(sweep.bind(gpu::BINDING_LIGHT_INTENSITY, layered));
    EXPECT_NO_THROW(sweep.bind(gpu::BINDING_VIEW_RADIANCE, flat));
    EXPECT_THROW(sweep.bind(gpu::BINDING_VIEW_RADIANCE, buffer), std::invalid_argument);  // an image binding
    EXPECT_THROW(sweep.bind(gpu::BINDING_SHAPES, flat), std::invalid_argument);           // a buffer binding
    EXPECT_THROW(sweep.bind(gpu::BINDING_LIGHT_INTENSITY, flat), std::invalid_argument);  // needs a 2D array
    EXPECT_THROW(sweep.bind(gpu::BINDING_COUNT, buffer), std::invalid_argument);          // not in the table
    EXPECT_EQ(std::string(sweep.spec(gpu::BINDING_LIGHT_FLUX).setting), "light_scale");

    // The reference's table has its own buffers at 12-16 and no images.
    ReferenceLayout reference(context());
    EXPECT_NO_THROW(reference.bind(gpu::BINDING_REF_CAMERA, buffer));
    EXPECT_THROW(reference.bind(gpu::BINDING_VIEW_RADIANCE, flat), std::invalid_argument);
    EXPECT_EQ(reference.spec(gpu::BINDING_FRAME).kind, vk::BindingKind::StorageBuffer);
    EXPECT_EQ(sweep.spec(gpu::BINDING_FRAME).kind, vk::BindingKind::UniformBuffer);
}

TEST(SpecConstants, InfoLaysOutFourByteEntriesSortedById) {
    vk::SpecConstants constants;
    constants.set(7, true).set(2, -3).set(4, 1.5f);
    const VkSpecializationInfo* info = constants.info();
    ASSERT_NE(info, nullptr);
    ASSERT_EQ(info->mapEntryCount, 3u);
    EXPECT_EQ(info->dataSize, 12u);
    EXPECT_EQ(info->pMapEntries[0].constantID, 2u);
    EXPECT_EQ(info->pMapEntries[1].constantID, 4u);
    EXPECT_EQ(info->pMapEntries[2].constantID, 7u);
    EXPECT_EQ(info->pMapEntries[1].offset, 4u);
    const auto* words = static_cast<const std::uint32_t*>(info->pData);
    EXPECT_EQ(static_cast<std::int32_t>(words[0]), -3);
    float f;
    std::memcpy(&f, &words[1], 4);
    EXPECT_EQ(f, 1.5f);
    EXPECT_EQ(words[2], std::uint32_t(VK_TRUE));
    EXPECT_EQ(vk::SpecConstants().info(), nullptr);
}

TEST_F(VulkanTest, StagedUploadReachesTheBuffer) {
    vk::CommandStream stream(context(), "upload test");
    vk::Buffer buffer(context(), 4096, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
                                           VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                      vk::MemoryUse::DeviceLocal, "upload test buffer");
    std::vector<std::uint32_t> data(1024);
    for (std::uint32_t i = 0; i < data.size(); ++i) data[i] = i * 2654435761u;
    vk::upload(stream, buffer, data.data(), data.size() * 4, /*forceStaging=*/true);
    std::vector<std::uint32_t> back(data.size(), 0);
    vk::download(stream, buffer, back.data(), back.size() * 4);
    EXPECT_EQ(back, data);
}

TEST_F(VulkanTest, SynchronizationValidationReportsAMissingBarrier) {
    // A dispatch writes the image and a copy reads it with no barrier between them: a
    // read-after-write hazard that synchronization validation must report, which proves the
    // fixture would catch one. (The layer of Debian 12, 1.3.239, reports this one but not a
    // write-after-write between two dispatches.)
    FillRig rig(context());
    VkPipeline pipeline = rig.cache.get(CAUSTICA_SHADER(selftest_fill));
    vk::Buffer readback(context(), FillRig::W * FillRig::H * 16, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                        vk::MemoryUse::Readback, "hazard readback");
    vk::Recorder rec(rig.stream.begin());
    const VkImage images[] = {rig.target.get(), rig.layers.get()};
    rec.imagesToGeneral(images);
    rec.bindDescriptorSet(rig.layout.pipelineLayout(), rig.layout.set());
    rec.bindPipeline(pipeline);
    gpu::SweepPush push{0, 0, 0, 0};
    rec.push(rig.layout.pipelineLayout(), &push, sizeof push);
    rec.dispatchCovering(FillRig::W, FillRig::H, 8, 8);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {FillRig::W, FillRig::H, 1};
    // No barrier on purpose.
    vkCmdCopyImageToBuffer(rec.commands(), rig.target.get(), VK_IMAGE_LAYOUT_GENERAL, readback.get(), 1, &region);
    rig.stream.submit();
    auto messages = takeValidationMessages();
    bool hazard = false;
    for (auto& m : messages) hazard |= m.id == "SYNC-HAZARD-READ-AFTER-WRITE";
    EXPECT_TRUE(hazard) << "no SYNC-HAZARD-READ-AFTER-WRITE among " << messages.size() << " messages:\n"
                        << test::formatMessages(messages);
}

// ---------------------------------------------------------------------------------------------
// Resource checks

Scene emptyScene(int width, int height, int slices) {
    Scene scene;
    scene.name = "empty";
    scene.render.width = width;
    scene.render.height = height;
    scene.render.slices = slices;
    return scene;
}

TEST_F(VulkanTest, TooLargeRenderThrowsAResourceErrorNamingTheSetting) {
    Renderer renderer(context());
    const auto before = context().allocator().stats().bytes;
    try {
        renderer.render(emptyScene(100000, 100000, 4));
        FAIL() << "rendered 100000 x 100000";
    } catch (const ResourceError& e) {
        EXPECT_EQ(e.setting(), "width");
        EXPECT_NE(std::string(e.what()).find("maxImageDimension2D"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("`width`"), std::string::npos) << e.what();
    }
    EXPECT_EQ(context().allocator().stats().bytes, before) << "memory was allocated before the check";

    try {
        renderer.render(emptyScene(64, 100000, 4));
        FAIL();
    } catch (const ResourceError& e) {
        EXPECT_EQ(e.setting(), "height");
    }
}

TEST_F(VulkanTest, CheckResourcesNamesTheLightGridAndTheMemory) {
    SweepSize s;
    s.width = 64;
    s.height = 48;
    s.lights = 1;
    s.planes = 8;
    s.lightWidth = context().limits().maxImageDimension2D + 1;
    s.lightHeight = 4;
    try {
        checkResources(context(), s);
        FAIL();
    } catch (const ResourceError& e) {
        EXPECT_EQ(e.setting(), "light_scale");
    }
    s.lightWidth = 64;
    EXPECT_NO_THROW(checkResources(context(), s));

    // A mesh too large for a storage buffer, or for the memory: the setting is `meshes`, and the
    // message says how many triangles need how much.
    SweepSize meshes = s;
    meshes.bufferBytes[7] = std::uint64_t(context().limits().maxStorageBufferRange) + 48;
    const std::uint64_t triangles = meshes.bufferBytes[7] / sizeof(gpu::GpuTriangle);
    try {
        checkResources(context(), meshes);
        FAIL();
    } catch (const ResourceError& e) {
        EXPECT_EQ(e.setting(), "meshes");
        EXPECT_NE(std::string(e.what()).find(fmt::format("{} triangles", triangles)), std::string::npos) << e.what();
    }

    // Within the dimension limit but far beyond any memory heap: 16 Ki x 16 Ki view images with
    // a light grid of the same size and 8 lights is 4 x 4 GiB + 2 x 64 GiB.
    const std::uint32_t d = std::min<std::uint32_t>(context().limits().maxImageDimension2D, 16384);
    s.width = s.height = s.lightWidth = s.lightHeight = d;
    s.lights = 8;
    const MemoryEstimate m = estimateMemory(s);
    std::uint64_t heaps = 0;
    for (std::uint32_t h = 0; h < context().memoryProperties().memoryHeapCount; ++h)
        heaps += context().memoryProperties().memoryHeaps[h].size;
    if (m.deviceBytes() > heaps && std::uint64_t(d) * d * 16 <= context().maxMemoryAllocationSize()) {
        EXPECT_THROW(checkResources(context(), s), ResourceError);
    }
}

TEST(MemoryEstimate, CountsImagesBuffersAndReadback) {
    SweepSize s;
    s.width = 640;
    s.height = 480;
    s.lightWidth = 320;
    s.lightHeight = 200;
    s.lights = 3;
    for (auto& b : s.bufferBytes) b = 16;
    s.bufferBytes[0] = sizeof(gpu::FrameParams);
    const MemoryEstimate m = estimateMemory(s);
    EXPECT_EQ(m.viewImages, 4ull * 640 * 480 * 16);
    EXPECT_EQ(m.lightImages, 2ull * 320 * 200 * 6 * 16);
    // The scene buffers, the forward transport's splat targets (its ledger of 4 floats per light
    // slot, then 6 floats per texel and light) and its light rays (two vec4 per texel and light,
    // in two buffers for even and odd planes).
    const std::uint64_t scene = sizeof(gpu::FrameParams) + (std::size(s.bufferBytes) - 1) * 16,
                        flux = 4ull * 4 * gpu::MAX_LIGHTS + 6ull * 4 * 320 * 200 * 3;
    // The light queues: a count per light, plane (at least one) and queue, and a ray id per texel,
    // light and queue; their indirect dispatches, three words each.
    const std::uint64_t queues = 4ull * 3 * 3 * (1 + 320 * 200), queueDispatch = 12ull * 3 * 3;
    // Without records: a token record buffer, the index's header and a dispatch for one plane.
    const std::uint64_t noRecords = 16 + 4 * 4 + 12;
    EXPECT_EQ(m.viewRecords, noRecords);
    EXPECT_EQ(m.buffers, scene + flux + 2ull * 16 * 2 * 320 * 200 * 3 + queues + queueDispatch + noRecords);
    EXPECT_EQ(m.readback, 640ull * 480 * 16);
    EXPECT_EQ(m.totalBytes(), m.viewImages + m.lightImages + m.buffers + m.readback);
    // The view rays' light records: 64 bytes each, a pool of them; the index has per plane three
    // words, per pixel a list head, per record a link and a sorted slot.
    SweepSize r = s;
    const std::uint64_t pixels = 640ull * 480;
    r.viewRecords = std::uint32_t(4 * pixels);
    r.planes = 100;
    EXPECT_EQ(estimateMemory(r).viewRecords, 64 * 4 * pixels + 4 * (4 + 3 * 100 + pixels + 2 * 4 * pixels) + 12 * 100);
    // The backward transport keeps no rays and no queues (token buffers are bound).
    s.transport = LightTransportKind::Gather;
    EXPECT_EQ(estimateMemory(s).buffers, scene + flux + 2 * 16 + 16 + queueDispatch + noRecords);
}

// ---------------------------------------------------------------------------------------------
// A tiny sweep through the real shaders

Scene sampleScene(int width, int height, int slices) {
    Scene scene = loadScene(std::string(CAUSTICA_SOURCE_DIR) + "/samples/fig4-ellipsoid.scene");
    scene.render.width = width;
    scene.render.height = height;
    scene.render.slices = slices;
    return scene;
}

TEST_F(VulkanTest, SweepRecordsTheExpectedDispatchesAndBarriers) {
    Scene scene = sampleScene(16, 12, 8);
    const std::uint64_t L = scene.lights.size(), N = 8;
    ASSERT_GE(L, 1u);
    Renderer renderer(context());
    std::vector<std::pair<int, int>> progress;
    RenderOptions options;
    options.progress = [&](int done, int planes) { progress.emplace_back(done, planes); };
    options.firstSubmissionPlanes = 2;
    options.submissionTargetMs = 1e-6;  // forces one plane per later submission
    options.skipEmptyPlanes = false;    // every plane is stepped, so the counts below hold
    options.skipStraightLight = false;  // and every plane's light is stepped
    RenderResult r = renderer.render(scene, options);

    EXPECT_EQ(r.image.width, 16);
    EXPECT_EQ(r.image.height, 12);
    EXPECT_EQ(r.planes, int(N));
    // The light transport the renderer uses: forward splatting needs float atomic adds.
    const bool splat = lightTransportOf(makeFrameParams(scene)) == LightTransportKind::Forward && context().atomicFloatAddSupported();
    // The sample has glass in view: its highlights are records the view rays leave.
    EXPECT_GT(r.viewRecords, 0u);
    EXPECT_EQ(r.viewRecordsDropped, 0u);
    if (splat) {
        // light_init per light + view_trace + the records' sort and scatter; per later plane
        // light_classify, light_splat for each of its three queues and light_resolve per light,
        // and view_answer; view_finish.
        EXPECT_EQ(r.dispatches, L + 3 + (N - 1) * (5 * L + 1) + 1);
        // layout transition, flux, record index and queues cleared, after the trace, sort and
        // scatter, four per later plane, around the readback copy, before the ledger's and
        // records' copies.
        EXPECT_EQ(r.barriers, 1 + 3 + 3 + 4 * (N - 1) + 2 + 1);
    } else {
        // light_init per light + view_trace + sort + scatter, (light_step per light +
        // view_answer) per later plane, view_finish.
        EXPECT_EQ(r.dispatches, L + 3 + (N - 1) * (L + 1) + 1);
        // layout transition, record index cleared, after trace, sort and scatter, two per later
        // plane, around the readback copy, before the records' copy.
        EXPECT_EQ(r.barriers, 1 + 1 + 3 + 2 * (N - 1) + 2 + 1);
    }
    // planes 0-1 in the first submission, then one plane each.
    EXPECT_EQ(r.submissions, 1 + (N - 2));
    ASSERT_EQ(progress.size(), r.submissions);
    for (std::size_t i = 1; i < progress.size(); ++i) EXPECT_GT(progress[i].first, progress[i - 1].first);
    EXPECT_EQ(progress.back(), std::make_pair(int(N), int(N)));
    if (context().timestampsSupported()) {
        EXPECT_TRUE(r.gpuTimeAvailable());
        EXPECT_GT(r.gpuMs, 0.0);
    }
    EXPECT_GE(r.wallMs, 0.0);

    std::size_t finite = 0;
    for (float v : r.image.pixels) finite += std::isfinite(v) ? 1 : 0;
    EXPECT_EQ(finite, r.image.pixels.size());
}

TEST_F(VulkanTest, RepeatedRendersReuseResourcesAndAgree) {
    Scene scene = sampleScene(16, 12, 4);
    Renderer renderer(context());
    RenderResult a = renderer.render(scene);
    const auto allocations = context().allocator().stats().allocations;
    RenderResult b = renderer.render(scene);
    EXPECT_EQ(context().allocator().stats().allocations, allocations) << "the second render allocated";
    ASSERT_EQ(a.image.pixels.size(), b.image.pixels.size());
    // The same picture up to the order of float additions: the light rays are queued by atomic
    // counters and splat their flux with float atomics, whose order between workgroups running at
    // once is not fixed (on any device).
    double peak = 1.0, largest = 0.0;
    for (std::size_t i = 0; i < a.image.pixels.size(); ++i) {
        peak = std::max(peak, double(std::abs(a.image.pixels[i])));
        largest = std::max(largest, double(std::abs(a.image.pixels[i] - b.image.pixels[i])));
    }
    EXPECT_LE(largest, 1e-5 * peak);
    // Not all black: the sample has a lit floor and an environment.
    float sum = 0;
    for (std::size_t i = 0; i < a.image.pixels.size(); i += 4) sum += a.image.pixels[i];
    EXPECT_GT(sum, 0.0f);

    // A different size re-creates the images and still renders.
    scene.render.width = 12;
    RenderResult c = renderer.render(scene);
    EXPECT_EQ(c.image.width, 12);
}

// ---------------------------------------------------------------------------------------------
// The `caustica render` and `caustica devices` commands

struct CommandRun {
    int status = -1;
    std::string output;  // stdout and stderr
};

CommandRun runCaustica(const std::string& arguments) {
    const auto log = std::filesystem::temp_directory_path() / ("caustica-render-" + std::to_string(::getpid()) + ".log");
    const std::string command = std::string("'") + CAUSTICA_BINARY + "' " + arguments + " >'" + log.string() + "' 2>&1";
    CommandRun run;
    const int raw = std::system(command.c_str());
    run.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    run.output = text.str();
    std::filesystem::remove(log);
    return run;
}

TEST(CliRender, RendersASampleWithValidationAndWritesTheImage) {
    const auto dir = std::filesystem::temp_directory_path() / ("caustica-render-test-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    const auto out = dir / "sub" / "fig4.exr";  // the missing folders are created
    CommandRun run = runCaustica(std::string("render '") + CAUSTICA_SOURCE_DIR +
                                 "/samples/fig4-ellipsoid.scene' --width 24 --height 16 --slices 4 --validate -o '" +
                                 out.string() + "'");
    ASSERT_EQ(run.status, 0) << run.output;
    EXPECT_NE(run.output.find("device: "), std::string::npos) << run.output;
    EXPECT_NE(run.output.find("24x16, 4 slices"), std::string::npos) << run.output;
    EXPECT_NE(run.output.find("wall: "), std::string::npos) << run.output;
    ImageRGBA image = readImage(out.string());
    EXPECT_EQ(image.width, 24);
    EXPECT_EQ(image.height, 16);
    std::filesystem::remove_all(dir);
}

TEST(CliRender, InvalidInputExitsWithTwo) {
    const std::string sample = std::string("'") + CAUSTICA_SOURCE_DIR + "/samples/fig4-ellipsoid.scene'";
    CommandRun missing = runCaustica("render /nonexistent/none.scene -q");
    EXPECT_EQ(missing.status, 2) << missing.output;

    CommandRun badKey = runCaustica("render " + sample + " --set no_such_key=1 -q");
    EXPECT_EQ(badKey.status, 2) << badKey.output;
    EXPECT_NE(badKey.output.find("no_such_key"), std::string::npos) << badKey.output;

    CommandRun badDevice = runCaustica("render " + sample + " --device no-such-device-anywhere -q");
    EXPECT_EQ(badDevice.status, 2) << badDevice.output;
    EXPECT_NE(badDevice.output.find("devices found"), std::string::npos) << badDevice.output;

    // Fits the language's limits (a 32768-texel light grid) but not a device whose images stop
    // below that: names the setting to lower. Larger devices would render it, slowly.
    if (test::sharedContext().limits().maxImageDimension2D >= 32768) return;
    CommandRun tooBig = runCaustica("render " + sample + " --width 8192 --height 8192 --set light_scale=4 -q");
    EXPECT_EQ(tooBig.status, 2) << tooBig.output;
    EXPECT_NE(tooBig.output.find("`light_scale`"), std::string::npos) << tooBig.output;
}

// The light the sweep cannot follow is reported, per light, for a scene with glass; a scene
// without glass has none to report.
TEST(CliRender, ReportsTheLightTheSweepCannotFollow) {
    const std::string out = (std::filesystem::temp_directory_path() / "caustica_ledger.png").string();
    const std::string sample = std::string("'") + CAUSTICA_SOURCE_DIR + "/samples/fig4-ellipsoid.scene'";
    CommandRun glass = runCaustica("render " + sample + " --width 32 --height 24 --set slices=16 -o '" + out + "'");
    ASSERT_EQ(glass.status, 0) << glass.output;
    EXPECT_NE(glass.output.find("light 1: not followed by the sweep:"), std::string::npos) << glass.output;
    EXPECT_NE(glass.output.find("turned back against the sweep"), std::string::npos) << glass.output;
    const std::filesystem::path opaque = std::filesystem::temp_directory_path() / "caustica_ledger.scene";
    {
        std::ofstream f(opaque);
        f << "render { width 16 height 12 slices 8 }\ncamera { eye 0 1 3  target 0 0 0  fov 40 }\n"
             "light { direction 0 -1 -0.3  irradiance 1 1 1 }\nbounds { min -1 -0.05 -1  max 1 1 1 }\n"
             "material white { albedo 1 1 1 }\nobject ball { material white  sphere { center 0 0.3 0  radius 0.2 } }\n"
             "object floor { material white  plane { point 0 0 0  normal 0 1 0 } }\n";
    }
    CommandRun plain = runCaustica("render '" + opaque.string() + "' -o '" + out + "'");
    ASSERT_EQ(plain.status, 0) << plain.output;
    EXPECT_EQ(plain.output.find("not followed"), std::string::npos) << plain.output;
    std::filesystem::remove(opaque);
    std::filesystem::remove(out);
}

TEST(CliDevices, ListsAtLeastOneDeviceAndMarksTheDefault) {
    CommandRun run = runCaustica("devices");
    ASSERT_EQ(run.status, 0) << run.output;
    EXPECT_NE(run.output.find("* [0]"), std::string::npos) << run.output;
}

}  // namespace
}  // namespace caustica
