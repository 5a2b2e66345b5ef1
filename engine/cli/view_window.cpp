#include "view_window.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_vulkan.h>

#include <caustica/vk/error.hpp>

namespace caustica::view {

namespace {

template <class T>
T make(VkStructureType type) {
    T value{};
    value.sType = type;
    return value;
}

void checkImgui(VkResult r) {
    if (r != VK_SUCCESS) throw vk::VulkanError(r, "ImGui Vulkan backend", __FILE__, __LINE__);
}

PFN_vkVoidFunction loadForImgui(const char* name, void* user) {
    auto* context = static_cast<vk::Context*>(user);
    PFN_vkVoidFunction f = vkGetDeviceProcAddr(context->device(), name);
    return f ? f : vkGetInstanceProcAddr(context->instance(), name);
}

void imageBarrier(VkCommandBuffer cb, VkImage image, VkImageLayout from, VkImageLayout to, VkPipelineStageFlags2 srcStage,
                  VkAccessFlags2 srcAccess, VkPipelineStageFlags2 dstStage, VkAccessFlags2 dstAccess) {
    auto b = make<VkImageMemoryBarrier2>(VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2);
    b.srcStageMask = srcStage;
    b.srcAccessMask = srcAccess;
    b.dstStageMask = dstStage;
    b.dstAccessMask = dstAccess;
    b.oldLayout = from;
    b.newLayout = to;
    b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.image = image;
    b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    auto dep = make<VkDependencyInfo>(VK_STRUCTURE_TYPE_DEPENDENCY_INFO);
    dep.imageMemoryBarrierCount = 1;
    dep.pImageMemoryBarriers = &b;
    vkCmdPipelineBarrier2(cb, &dep);
}

// After a copy into `buffer`: makes it visible to the host.
void hostReadBarrier(VkCommandBuffer cb, VkBuffer buffer) {
    auto mb = make<VkBufferMemoryBarrier2>(VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER_2);
    mb.srcStageMask = VK_PIPELINE_STAGE_2_COPY_BIT;
    mb.srcAccessMask = VK_ACCESS_2_TRANSFER_WRITE_BIT;
    mb.dstStageMask = VK_PIPELINE_STAGE_2_HOST_BIT;
    mb.dstAccessMask = VK_ACCESS_2_HOST_READ_BIT;
    mb.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    mb.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    mb.buffer = buffer;
    mb.size = VK_WHOLE_SIZE;
    auto dep = make<VkDependencyInfo>(VK_STRUCTURE_TYPE_DEPENDENCY_INFO);
    dep.bufferMemoryBarrierCount = 1;
    dep.pBufferMemoryBarriers = &mb;
    vkCmdPipelineBarrier2(cb, &dep);
}

void beginOneTimeCommands(VkCommandBuffer cb) {
    VK_CHECK(vkResetCommandBuffer(cb, 0));
    auto begin = make<VkCommandBufferBeginInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO);
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    VK_CHECK(vkBeginCommandBuffer(cb, &begin));
}

// The panel's render pass: draws over what the copy left (load), stays a colour attachment
// (the barriers after it move the image on to presentation or readback).
VkRenderPass createPanelRenderPass(VkDevice device, VkFormat format) {
    VkAttachmentDescription color{};
    color.format = format;
    color.samples = VK_SAMPLE_COUNT_1_BIT;
    color.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
    color.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    color.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    color.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    color.initialLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    color.finalLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    VkAttachmentReference ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass{};
    subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    subpass.colorAttachmentCount = 1;
    subpass.pColorAttachments = &ref;
    VkSubpassDependency deps[2]{};
    deps[0].srcSubpass = VK_SUBPASS_EXTERNAL;
    deps[0].dstSubpass = 0;
    deps[0].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    deps[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    deps[0].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    deps[0].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    deps[1].srcSubpass = 0;
    deps[1].dstSubpass = VK_SUBPASS_EXTERNAL;
    deps[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    deps[1].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    deps[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    deps[1].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    auto rpInfo = make<VkRenderPassCreateInfo>(VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO);
    rpInfo.attachmentCount = 1;
    rpInfo.pAttachments = &color;
    rpInfo.subpassCount = 1;
    rpInfo.pSubpasses = &subpass;
    rpInfo.dependencyCount = 2;
    rpInfo.pDependencies = deps;
    VkRenderPass renderPass = VK_NULL_HANDLE;
    VK_CHECK(vkCreateRenderPass(device, &rpInfo, nullptr, &renderPass));
    return renderPass;
}

VkDescriptorPool createImguiPool(VkDevice device) {
    VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 16}};
    auto dpInfo = make<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
    dpInfo.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    dpInfo.maxSets = 16;
    dpInfo.poolSizeCount = 1;
    dpInfo.pPoolSizes = sizes;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    VK_CHECK(vkCreateDescriptorPool(device, &dpInfo, nullptr, &pool));
    return pool;
}

// Submits `cb`, waiting for `wait` at the copy stage; signals `signal` and `fence` when done.
void submitCommands(VkQueue queue, VkCommandBuffer cb, VkSemaphore wait, VkSemaphore signal, VkFence fence) {
    auto waitInfo = make<VkSemaphoreSubmitInfo>(VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO);
    waitInfo.semaphore = wait;
    waitInfo.stageMask = VK_PIPELINE_STAGE_2_COPY_BIT;
    auto signalInfo = make<VkSemaphoreSubmitInfo>(VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO);
    signalInfo.semaphore = signal;
    signalInfo.stageMask = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
    auto cbInfo = make<VkCommandBufferSubmitInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO);
    cbInfo.commandBuffer = cb;
    auto info = make<VkSubmitInfo2>(VK_STRUCTURE_TYPE_SUBMIT_INFO_2);
    info.waitSemaphoreInfoCount = 1;
    info.pWaitSemaphoreInfos = &waitInfo;
    info.commandBufferInfoCount = 1;
    info.pCommandBufferInfos = &cbInfo;
    info.signalSemaphoreInfoCount = 1;
    info.pSignalSemaphoreInfos = &signalInfo;
    VK_CHECK(vkQueueSubmit2(queue, 1, &info, fence));
}

VkResult presentImage(VkQueue queue, VkSwapchainKHR swapchain, std::uint32_t index, VkSemaphore wait) {
    auto presentInfo = make<VkPresentInfoKHR>(VK_STRUCTURE_TYPE_PRESENT_INFO_KHR);
    presentInfo.waitSemaphoreCount = 1;
    presentInfo.pWaitSemaphores = &wait;
    presentInfo.swapchainCount = 1;
    presentInfo.pSwapchains = &swapchain;
    presentInfo.pImageIndices = &index;
    return vkQueuePresentKHR(queue, &presentInfo);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Window

Window::Window(int width, int height, const std::string& title) {
    glfwSetErrorCallback([](int code, const char* text) { fmt::print(stderr, "glfw: error {}: {}\n", code, text); });
    if (!glfwInit()) throw std::runtime_error("cannot open a window: glfwInit failed (is DISPLAY set?)");
    if (!glfwVulkanSupported()) {
        glfwTerminate();
        throw std::runtime_error("cannot open a window: GLFW finds no Vulkan loader");
    }
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    window_ = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
    if (!window_) {
        glfwTerminate();
        throw std::runtime_error("cannot open a window: glfwCreateWindow failed");
    }
}

Window::~Window() {
    if (window_) glfwDestroyWindow(window_);
    glfwTerminate();
}

void Window::prepareContext(vk::ContextOptions& options) {
    std::uint32_t count = 0;
    const char** names = glfwGetRequiredInstanceExtensions(&count);
    for (std::uint32_t i = 0; i < count; ++i) options.instanceExtensions.emplace_back(names[i]);
    options.deviceExtensions.emplace_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
    options.acceptQueueFamily = [](VkInstance instance, VkPhysicalDevice device, std::uint32_t family,
                                   const VkQueueFamilyProperties& props) {
        return (props.queueFlags & VK_QUEUE_GRAPHICS_BIT) != 0 &&
               glfwGetPhysicalDevicePresentationSupport(instance, device, family) == GLFW_TRUE;
    };
}

// ---------------------------------------------------------------------------------------------
// Presenter

Presenter::Presenter(vk::Context& context, GLFWwindow* window) : context_(&context), window_(window) {
    VkDevice device = context.device();
    VK_CHECK(glfwCreateWindowSurface(context.instance(), window, nullptr, &surface_));
    VkBool32 supported = VK_FALSE;
    VK_CHECK(vkGetPhysicalDeviceSurfaceSupportKHR(context.physicalDevice(), context.queueFamily(), surface_, &supported));
    if (!supported) throw std::runtime_error("the device's queue cannot present to this window");

    auto poolInfo = make<VkCommandPoolCreateInfo>(VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO);
    poolInfo.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    poolInfo.queueFamilyIndex = context.queueFamily();
    VK_CHECK(vkCreateCommandPool(device, &poolInfo, nullptr, &pool_));
    auto alloc = make<VkCommandBufferAllocateInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO);
    alloc.commandPool = pool_;
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    VK_CHECK(vkAllocateCommandBuffers(device, &alloc, &commands_));
    auto fenceInfo = make<VkFenceCreateInfo>(VK_STRUCTURE_TYPE_FENCE_CREATE_INFO);
    fenceInfo.flags = VK_FENCE_CREATE_SIGNALED_BIT;
    VK_CHECK(vkCreateFence(device, &fenceInfo, nullptr, &fence_));
    auto semInfo = make<VkSemaphoreCreateInfo>(VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO);
    VK_CHECK(vkCreateSemaphore(device, &semInfo, nullptr, &acquired_));

    createSwapchain();

    renderPass_ = createPanelRenderPass(device, format_);
    // Framebuffers need the render pass; createSwapchain() made the views.
    destroySwapchain();
    createSwapchain();

    imguiPool_ = createImguiPool(device);

    // The backend is compiled with IMGUI_IMPL_VULKAN_NO_PROTOTYPES: it calls through pointers
    // loaded here (volk's globals and the backend's own would otherwise share names).
    if (!ImGui_ImplVulkan_LoadFunctions(loadForImgui, context_))
        throw std::runtime_error("the ImGui Vulkan backend could not load its functions");
    ImGui_ImplVulkan_InitInfo info{};
    info.Instance = context.instance();
    info.PhysicalDevice = context.physicalDevice();
    info.Device = device;
    info.QueueFamily = context.queueFamily();
    info.Queue = context.queue();
    info.DescriptorPool = imguiPool_;
    info.Subpass = 0;
    info.MinImageCount = minImages_;
    info.ImageCount = std::uint32_t(images_.size());
    info.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
    info.CheckVkResultFn = checkImgui;
    ImGui_ImplVulkan_Init(&info, renderPass_);
    imguiReady_ = true;

    // Font atlas upload.
    VK_CHECK(vkWaitForFences(device, 1, &fence_, VK_TRUE, UINT64_MAX));
    beginOneTimeCommands(commands_);
    ImGui_ImplVulkan_CreateFontsTexture(commands_);
    VK_CHECK(vkEndCommandBuffer(commands_));
    context.submitAndWait(commands_, fence_);
    ImGui_ImplVulkan_DestroyFontUploadObjects();
}

Presenter::~Presenter() {
    VkDevice device = context_->device();
    vkDeviceWaitIdle(device);
    if (imguiReady_) ImGui_ImplVulkan_Shutdown();
    destroySwapchain();
    staging_ = {};
    readback_ = {};
    if (imguiPool_) vkDestroyDescriptorPool(device, imguiPool_, nullptr);
    if (renderPass_) vkDestroyRenderPass(device, renderPass_, nullptr);
    if (acquired_) vkDestroySemaphore(device, acquired_, nullptr);
    if (fence_) vkDestroyFence(device, fence_, nullptr);
    if (pool_) vkDestroyCommandPool(device, pool_, nullptr);
    if (surface_) vkDestroySurfaceKHR(context_->instance(), surface_, nullptr);
}

void Presenter::createSwapchain() {
    VkPhysicalDevice physical = context_->physicalDevice();
    VkDevice device = context_->device();
    VkSurfaceCapabilitiesKHR caps{};
    VK_CHECK(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(physical, surface_, &caps));

    std::uint32_t n = 0;
    VK_CHECK(vkGetPhysicalDeviceSurfaceFormatsKHR(physical, surface_, &n, nullptr));
    std::vector<VkSurfaceFormatKHR> formats(n);
    VK_CHECK(vkGetPhysicalDeviceSurfaceFormatsKHR(physical, surface_, &n, formats.data()));
    // UNORM formats: the viewer encodes sRGB itself (and ImGui's colours are meant unconverted).
    VkSurfaceFormatKHR chosen{VK_FORMAT_UNDEFINED, VK_COLOR_SPACE_SRGB_NONLINEAR_KHR};
    for (VkFormat want : {VK_FORMAT_B8G8R8A8_UNORM, VK_FORMAT_R8G8B8A8_UNORM})
        for (auto& f : formats)
            if (chosen.format == VK_FORMAT_UNDEFINED && f.format == want &&
                f.colorSpace == VK_COLOR_SPACE_SRGB_NONLINEAR_KHR)
                chosen = f;
    if (chosen.format == VK_FORMAT_UNDEFINED) throw std::runtime_error("the window offers no 8-bit UNORM RGBA/BGRA format");
    format_ = chosen.format;
    bgra_ = format_ == VK_FORMAT_B8G8R8A8_UNORM;

    const VkImageUsageFlags usage =
        VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
    if ((caps.supportedUsageFlags & usage) != usage)
        throw std::runtime_error("the window's swapchain images cannot be copied to and from");

    int fbw = 0, fbh = 0;
    glfwGetFramebufferSize(window_, &fbw, &fbh);
    if (caps.currentExtent.width != 0xFFFFFFFFu) extent_ = caps.currentExtent;
    else extent_ = {std::uint32_t(std::max(1, fbw)), std::uint32_t(std::max(1, fbh))};
    extent_.width = std::clamp(extent_.width, caps.minImageExtent.width, caps.maxImageExtent.width);
    extent_.height = std::clamp(extent_.height, caps.minImageExtent.height, caps.maxImageExtent.height);
    extent_.width = std::max(1u, extent_.width);
    extent_.height = std::max(1u, extent_.height);

    std::uint32_t modes = 0;
    VK_CHECK(vkGetPhysicalDeviceSurfacePresentModesKHR(physical, surface_, &modes, nullptr));
    std::vector<VkPresentModeKHR> presentModes(modes);
    VK_CHECK(vkGetPhysicalDeviceSurfacePresentModesKHR(physical, surface_, &modes, presentModes.data()));
    // Frames take as long as the sweep does; waiting for vertical blank would only add to that.
    VkPresentModeKHR mode = VK_PRESENT_MODE_FIFO_KHR;
    for (VkPresentModeKHR want : {VK_PRESENT_MODE_FIFO_KHR, VK_PRESENT_MODE_MAILBOX_KHR, VK_PRESENT_MODE_IMMEDIATE_KHR})
        if (std::find(presentModes.begin(), presentModes.end(), want) != presentModes.end()) mode = want;

    minImages_ = std::max(2u, caps.minImageCount);
    std::uint32_t count = caps.minImageCount + 1;
    if (caps.maxImageCount > 0) count = std::min(count, caps.maxImageCount);

    auto info = make<VkSwapchainCreateInfoKHR>(VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR);
    info.surface = surface_;
    info.minImageCount = count;
    info.imageFormat = format_;
    info.imageColorSpace = chosen.colorSpace;
    info.imageExtent = extent_;
    info.imageArrayLayers = 1;
    info.imageUsage = usage;
    info.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
    info.preTransform = caps.currentTransform;
    info.compositeAlpha = (caps.supportedCompositeAlpha & VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR)
                              ? VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR
                              : VkCompositeAlphaFlagBitsKHR(caps.supportedCompositeAlpha & -caps.supportedCompositeAlpha);
    info.presentMode = mode;
    info.clipped = VK_TRUE;
    VK_CHECK(vkCreateSwapchainKHR(device, &info, nullptr, &swapchain_));

    std::uint32_t imageCount = 0;
    VK_CHECK(vkGetSwapchainImagesKHR(device, swapchain_, &imageCount, nullptr));
    images_.resize(imageCount);
    VK_CHECK(vkGetSwapchainImagesKHR(device, swapchain_, &imageCount, images_.data()));
    auto semInfo = make<VkSemaphoreCreateInfo>(VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO);
    for (VkImage image : images_) {
        auto viewInfo = make<VkImageViewCreateInfo>(VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO);
        viewInfo.image = image;
        viewInfo.viewType = VK_IMAGE_VIEW_TYPE_2D;
        viewInfo.format = format_;
        viewInfo.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        VkImageView view = VK_NULL_HANDLE;
        VK_CHECK(vkCreateImageView(device, &viewInfo, nullptr, &view));
        views_.push_back(view);
        VkSemaphore sem = VK_NULL_HANDLE;
        VK_CHECK(vkCreateSemaphore(device, &semInfo, nullptr, &sem));
        renderDone_.push_back(sem);
        if (renderPass_) {
            auto fbInfo = make<VkFramebufferCreateInfo>(VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO);
            fbInfo.renderPass = renderPass_;
            fbInfo.attachmentCount = 1;
            fbInfo.pAttachments = &view;
            fbInfo.width = extent_.width;
            fbInfo.height = extent_.height;
            fbInfo.layers = 1;
            VkFramebuffer fb = VK_NULL_HANDLE;
            VK_CHECK(vkCreateFramebuffer(device, &fbInfo, nullptr, &fb));
            framebuffers_.push_back(fb);
        }
    }
    const VkDeviceSize bytes = VkDeviceSize(extent_.width) * extent_.height * 4;
    staging_ = vk::Buffer(*context_, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, vk::MemoryUse::Upload, "viewer staging");
    readback_ = vk::Buffer(*context_, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, vk::MemoryUse::Readback, "viewer readback");
}

void Presenter::destroySwapchain() noexcept {
    VkDevice device = context_->device();
    for (auto fb : framebuffers_) vkDestroyFramebuffer(device, fb, nullptr);
    for (auto v : views_) vkDestroyImageView(device, v, nullptr);
    for (auto s : renderDone_) vkDestroySemaphore(device, s, nullptr);
    framebuffers_.clear();
    views_.clear();
    renderDone_.clear();
    images_.clear();
    if (swapchain_) vkDestroySwapchainKHR(device, swapchain_, nullptr);
    swapchain_ = VK_NULL_HANDLE;
}

void Presenter::recreate() {
    int w = 0, h = 0;
    glfwGetFramebufferSize(window_, &w, &h);
    while ((w == 0 || h == 0) && !glfwWindowShouldClose(window_)) {  // minimised
        glfwWaitEvents();
        glfwGetFramebufferSize(window_, &w, &h);
    }
    VK_CHECK(vkDeviceWaitIdle(context_->device()));
    destroySwapchain();
    createSwapchain();
    if (imguiReady_) ImGui_ImplVulkan_SetMinImageCount(minImages_);
}

bool Presenter::present(const std::vector<std::uint8_t>& pixels, ImDrawData* ui, std::vector<std::uint8_t>* capture) {
    VkDevice device = context_->device();
    VK_CHECK(vkWaitForFences(device, 1, &fence_, VK_TRUE, UINT64_MAX));

    std::uint32_t index = 0;
    VkResult r = vkAcquireNextImageKHR(device, swapchain_, UINT64_MAX, acquired_, VK_NULL_HANDLE, &index);
    if (r == VK_ERROR_OUT_OF_DATE_KHR) {
        recreate();
        return false;
    }
    if (r != VK_SUCCESS && r != VK_SUBOPTIMAL_KHR) throw vk::VulkanError(r, "vkAcquireNextImageKHR", __FILE__, __LINE__);
    VK_CHECK(vkResetFences(device, 1, &fence_));

    const VkDeviceSize bytes = VkDeviceSize(extent_.width) * extent_.height * 4;
    if (pixels.size() != bytes) throw std::logic_error("present: pixels do not match the swapchain size");
    staging_.write(pixels.data(), bytes);

    VkImage image = images_[index];
    beginOneTimeCommands(commands_);
    // The acquire semaphore is waited for at the copy stage; the barrier chains to it.
    imageBarrier(commands_, image, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                 VK_PIPELINE_STAGE_2_COPY_BIT, 0, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {extent_.width, extent_.height, 1};
    vkCmdCopyBufferToImage(commands_, staging_.get(), image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    imageBarrier(commands_, image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                 VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                 VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                 VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);

    auto rp = make<VkRenderPassBeginInfo>(VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO);
    rp.renderPass = renderPass_;
    rp.framebuffer = framebuffers_[index];
    rp.renderArea = {{0, 0}, extent_};
    vkCmdBeginRenderPass(commands_, &rp, VK_SUBPASS_CONTENTS_INLINE);
    if (ui) ImGui_ImplVulkan_RenderDrawData(ui, commands_);
    vkCmdEndRenderPass(commands_);

    if (capture) {
        imageBarrier(commands_, image, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT);
        vkCmdCopyImageToBuffer(commands_, image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_.get(), 1, &region);
        hostReadBarrier(commands_, readback_.get());
        imageBarrier(commands_, image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR,
                     VK_PIPELINE_STAGE_2_COPY_BIT, 0, VK_PIPELINE_STAGE_2_NONE, 0);
    } else {
        imageBarrier(commands_, image, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR,
                     VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_NONE, 0);
    }
    VK_CHECK(vkEndCommandBuffer(commands_));

    submitCommands(context_->queue(), commands_, acquired_, renderDone_[index], fence_);
    r = presentImage(context_->queue(), swapchain_, index, renderDone_[index]);

    if (capture) {
        VK_CHECK(vkWaitForFences(device, 1, &fence_, VK_TRUE, UINT64_MAX));
        capture->resize(bytes);
        readback_.read(capture->data(), bytes);
        if (bgra_)
            for (std::size_t i = 0; i < capture->size(); i += 4) std::swap((*capture)[i], (*capture)[i + 2]);
    }
    if (r == VK_ERROR_OUT_OF_DATE_KHR || r == VK_SUBOPTIMAL_KHR) {
        recreate();
        return r == VK_SUBOPTIMAL_KHR;
    }
    if (r != VK_SUCCESS) throw vk::VulkanError(r, "vkQueuePresentKHR", __FILE__, __LINE__);
    return true;
}

}  // namespace caustica::view
