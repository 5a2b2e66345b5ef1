// GoogleTest fixture for tests that use the GPU: one Vulkan context per test binary, with the
// validation layer (synchronization validation included) on. A test fails when any validation
// warning or error was recorded while it ran.
#pragma once

#include <memory>
#include <string>

#include <gtest/gtest.h>

#include <caustica/vk/context.hpp>

namespace caustica::test {

// The shared context, created on first use. Throws (and so fails the test) when no suitable
// Vulkan device exists.
inline vk::Context& sharedContext() {
    static std::unique_ptr<vk::Context> context = [] {
        vk::ContextOptions options;
        options.validate = true;
        return std::make_unique<vk::Context>(options);
    }();
    return *context;
}

inline std::string formatMessages(const std::vector<vk::ValidationMessage>& messages) {
    std::string out;
    for (const auto& m : messages) out += "  [" + m.id + "] " + m.text + "\n";
    return out;
}

class VulkanTest : public ::testing::Test {
protected:
    static vk::Context& context() { return sharedContext(); }

    void SetUp() override {
        ASSERT_NO_THROW(sharedContext()) << "no Vulkan context";
        contextReady_ = true;
        context().clearValidationMessages();
    }

    void TearDown() override {
        if (!contextReady_) return;
        auto messages = context().validationMessages();
        context().clearValidationMessages();
        EXPECT_TRUE(messages.empty()) << messages.size() << " validation message(s):\n" << formatMessages(messages);
    }

    // For tests that provoke validation messages on purpose: returns and clears what was recorded.
    std::vector<vk::ValidationMessage> takeValidationMessages() {
        auto messages = context().validationMessages();
        context().clearValidationMessages();
        return messages;
    }

private:
    bool contextReady_ = false;
};

}  // namespace caustica::test
