#include "command_common.hpp"

#include <fmt/format.h>

#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/parser.hpp>

#include "command.hpp"

namespace caustica::cli {

std::vector<Override> commandOverrides(std::optional<int> width, std::optional<int> height, std::optional<int> slices,
                                       const std::vector<std::string>& sets) {
    std::vector<Override> overrides;
    auto option = [&](const char* key, std::optional<int> value) {
        if (value) overrides.push_back({fmt::format("render.{}", key), std::to_string(*value), fmt::format("--{} {}", key, *value)});
    };
    option("width", width);
    option("height", height);
    option("slices", slices);
    for (const auto& s : sets) overrides.push_back(setArgument(s));
    return overrides;
}

std::optional<Scene> loadSceneWithOverrides(const std::string& command, const std::string& path,
                                            std::optional<int> width, std::optional<int> height,
                                            std::optional<int> slices, const std::vector<std::string>& sets,
                                            SyntaxTree* source) {
    (void)command;  // the diagnostics name the file or the argument themselves
    LoadResult loaded = loadSceneFile(path, commandOverrides(width, height, slices, sets), source);
    for (const auto& d : loaded.diagnostics) fmt::print(stderr, "{}\n", d.str());
    if (!loaded.ok()) return std::nullopt;
    return std::move(*loaded.scene);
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
