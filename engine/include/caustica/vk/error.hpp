// Typed errors of the Vulkan layer and VK_CHECK.
#pragma once

#include <stdexcept>
#include <string>

#include <volk.h>

namespace caustica::vk {

// "VK_ERROR_DEVICE_LOST", "VK_TIMEOUT", ...; "VkResult(<n>)" for values this build does not know.
std::string resultName(VkResult result);

// A Vulkan call returned something other than VK_SUCCESS. Carries the call as written, where it
// was made and what it returned.
class VulkanError : public std::runtime_error {
public:
    VulkanError(VkResult result, std::string expression, std::string file, int line);
    VulkanError(VkResult result, std::string expression, std::string file, int line, const std::string& detail);

    VkResult result() const noexcept { return result_; }
    const std::string& expression() const noexcept { return expression_; }
    const std::string& file() const noexcept { return file_; }
    int line() const noexcept { return line_; }
    bool deviceLost() const noexcept { return result_ == VK_ERROR_DEVICE_LOST; }

private:
    VkResult result_;
    std::string expression_;
    std::string file_;
    int line_;
};

// No device satisfies the request, or the one asked for (--device) does not exist. The message
// lists the devices that were found.
class DeviceSelectionError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

}  // namespace caustica::vk

// Throws caustica::vk::VulkanError unless `expr` returns VK_SUCCESS.
#define VK_CHECK(expr)                                                                       \
    do {                                                                                     \
        const VkResult caustica_vk_result_ = (expr);                                         \
        if (caustica_vk_result_ != VK_SUCCESS)                                               \
            throw ::caustica::vk::VulkanError(caustica_vk_result_, #expr, __FILE__, __LINE__); \
    } while (false)
