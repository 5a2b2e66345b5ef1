#include "command_common.hpp"

#include <stdexcept>

#include <fmt/format.h>

#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>

#include "command.hpp"

namespace caustica::cli {

std::optional<Scene> loadSceneWithOverrides(const std::string& command, const std::string& path,
                                            std::optional<int> width, std::optional<int> height,
                                            std::optional<int> slices, const std::vector<std::string>& sets) {
    LoadResult loaded = loadSceneFile(path);
    for (const auto& d : loaded.diagnostics) fmt::print(stderr, "{}\n", d.str());
    if (!loaded.ok()) return std::nullopt;
    Scene scene = std::move(*loaded.scene);
    try {
        if (width) applyOptionOverride(scene, "--width", "width", *width);
        if (height) applyOptionOverride(scene, "--height", "height", *height);
        if (slices) applyOptionOverride(scene, "--slices", "slices", *slices);
        for (const auto& s : sets) applyOverride(scene, s);
    } catch (const std::invalid_argument& e) {
        fmt::print(stderr, "caustica {}: error: {}\n", command, e.what());
        return std::nullopt;
    }
    return scene;
}

std::unique_ptr<vk::Context> openContext(const std::string& command, const std::string& device, bool validate,
                                         bool quiet, int& exitCode) {
    vk::ContextOptions options;
    options.validate = validate;
    options.device = device;
    std::unique_ptr<vk::Context> context;
    try {
        context = std::make_unique<vk::Context>(options);
    } catch (const vk::DeviceSelectionError& e) {
        fmt::print(stderr, "caustica {}: error: {}\n", command, e.what());
        exitCode = device.empty() ? kExitFailure : kExitInvalid;
        return nullptr;
    }
    const vk::DeviceInfo& info = context->deviceInfo();
    if (!quiet)
        fmt::print("device: {} ({}, {}){}\n", info.name, vk::deviceTypeName(info.type), info.driver,
                   context->validationEnabled() ? ", validation on" : "");
    exitCode = kExitOk;
    return context;
}

int validationExitCode(const std::string& command, const vk::Context& context) {
    const auto messages = context.validationMessages();
    if (messages.empty()) return kExitOk;
    fmt::print(stderr, "caustica {}: error: validation reported {} message(s):\n", command, messages.size());
    for (const auto& m : messages) fmt::print(stderr, "  {}\n", m.text);
    return kExitFailure;
}

}  // namespace caustica::cli
