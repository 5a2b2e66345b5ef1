// GoogleTest fixture for tests that render: the shared Vulkan context of vk_test.hpp, and one
// Renderer and one ReferenceRenderer per test suite. Both are made on first use, inside a test
// (so that a failure to make one is that test's), kept for the suite's other tests (pipelines are
// compiled once per suite instead of once per render) and given back after its last test.
#pragma once

#include <memory>

#include <gtest/gtest.h>

#include <caustica/reference.hpp>
#include <caustica/renderer.hpp>

#include "vk_test.hpp"

namespace caustica::test {

class RenderTest : public VulkanTest {
public:
    // Validation messages recorded while the renderers are taken down fail the suite.
    static void TearDownTestSuite() {
        if (!renderer_ && !reference_) return;
        renderer_.reset();
        reference_.reset();
        auto messages = sharedContext().validationMessages();
        sharedContext().clearValidationMessages();
        EXPECT_TRUE(messages.empty()) << messages.size() << " validation message(s) taking the renderers down:\n"
                                      << formatMessages(messages);
    }

protected:
    static Renderer& renderer() {
        if (!renderer_) renderer_ = std::make_unique<Renderer>(sharedContext());
        return *renderer_;
    }
    static ReferenceRenderer& referenceRenderer() {
        if (!reference_) reference_ = std::make_unique<ReferenceRenderer>(sharedContext());
        return *reference_;
    }

private:
    static inline std::unique_ptr<Renderer> renderer_;
    static inline std::unique_ptr<ReferenceRenderer> reference_;
};

}  // namespace caustica::test
