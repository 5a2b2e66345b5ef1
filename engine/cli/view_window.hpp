// The viewer's window: GLFW, a Vulkan surface and swapchain on the context's queue, and the
// Dear ImGui backends. present() copies the tone-mapped render into the swapchain image through a
// staging buffer (vkCmdCopyBufferToImage) and draws the panel on top in a render pass.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <volk.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <caustica/vk/context.hpp>
#include <caustica/vk/memory.hpp>

struct ImDrawData;

namespace caustica::view {

// glfwInit/glfwTerminate and the window, created before the Vulkan context (which needs the
// instance extensions GLFW names and a queue family that can present to it).
class Window {
public:
    Window(int width, int height, const std::string& title);
    ~Window();
    Window(const Window&) = delete;
    Window& operator=(const Window&) = delete;

    GLFWwindow* get() const noexcept { return window_; }
    // Context options that let the context present to this window.
    static void prepareContext(vk::ContextOptions& options);

private:
    GLFWwindow* window_ = nullptr;
};

class Presenter {
public:
    Presenter(vk::Context& context, GLFWwindow* window);
    ~Presenter();
    Presenter(const Presenter&) = delete;
    Presenter& operator=(const Presenter&) = delete;

    // The swapchain size; pixels handed to present() must have this size.
    std::uint32_t width() const noexcept { return extent_.width; }
    std::uint32_t height() const noexcept { return extent_.height; }
    // Whether present() wants pixels as B,G,R,A bytes (else R,G,B,A); already sRGB-encoded.
    bool bgra() const noexcept { return bgra_; }

    // One frame: `pixels` (width() x height() x 4 bytes, top row first) and then `ui` on top.
    // With `capture`, the finished window image is copied back (R,G,B,A bytes).
    // Returns false when the swapchain had to be rebuilt (window resized); call again.
    bool present(const std::vector<std::uint8_t>& pixels, ImDrawData* ui, std::vector<std::uint8_t>* capture = nullptr);

    // Rebuilds the swapchain for the window's current framebuffer size.
    void recreate();

private:
    void createSwapchain();
    void destroySwapchain() noexcept;

    vk::Context* context_;
    GLFWwindow* window_;
    VkSurfaceKHR surface_ = VK_NULL_HANDLE;
    VkSwapchainKHR swapchain_ = VK_NULL_HANDLE;
    VkFormat format_ = VK_FORMAT_UNDEFINED;
    bool bgra_ = true;
    VkExtent2D extent_{0, 0};
    std::vector<VkImage> images_;
    std::vector<VkImageView> views_;
    std::vector<VkFramebuffer> framebuffers_;
    std::vector<VkSemaphore> renderDone_;  // one per swapchain image
    VkSemaphore acquired_ = VK_NULL_HANDLE;
    VkRenderPass renderPass_ = VK_NULL_HANDLE;
    VkDescriptorPool imguiPool_ = VK_NULL_HANDLE;
    VkCommandPool pool_ = VK_NULL_HANDLE;
    VkCommandBuffer commands_ = VK_NULL_HANDLE;
    VkFence fence_ = VK_NULL_HANDLE;
    vk::Buffer staging_;
    vk::Buffer readback_;
    bool imguiReady_ = false;
    std::uint32_t minImages_ = 2;
};

}  // namespace caustica::view
