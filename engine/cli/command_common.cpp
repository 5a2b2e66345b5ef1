#include "command_common.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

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
                                            SyntaxTree* source, std::string* errors) {
    (void)command;  // the diagnostics name the file or the argument themselves
    LoadResult loaded = loadSceneFile(path, commandOverrides(width, height, slices, sets), source);
    for (const auto& d : loaded.diagnostics) {
        fmt::print(stderr, "{}\n", d.str());
        if (errors) *errors += d.str() + "\n";
    }
    if (!loaded.ok()) return std::nullopt;
    return std::move(*loaded.scene);
}

std::vector<std::string> sampleScenes() {
    std::vector<std::string> found;
    for (const char* dir : {"samples", CAUSTICA_SOURCE_DIR "/samples"}) {
        std::error_code ec;
        if (!std::filesystem::is_directory(dir, ec)) continue;
        for (const auto& e : std::filesystem::directory_iterator(dir))
            if (e.path().extension() == ".scene") found.push_back(e.path().string());
        if (!found.empty()) break;
    }
    std::sort(found.begin(), found.end());
    return found;
}

std::vector<std::string> paperSampleScenes() {
    std::vector<std::string> found = sampleScenes();
    std::erase_if(found, [](const std::string& p) { return !std::filesystem::path(p).filename().string().starts_with("fig"); });
    return found;
}

std::string readFileBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("cannot read " + path);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

std::string contentHash(const std::string& bytes) {
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
    return fmt::format("{:016x}", h);
}

std::unique_ptr<vk::Context> openContext(const std::string& command, const std::string& device, bool validate,
                                         bool quiet, int& exitCode, std::string* error) {
    vk::ContextOptions options;
    options.validate = validate;
    options.device = device;
    std::unique_ptr<vk::Context> context;
    try {
        context = std::make_unique<vk::Context>(options);
    } catch (const vk::DeviceSelectionError& e) {
        fmt::print(stderr, "caustica {}: error: {}\n", command, e.what());
        if (error) *error = e.what();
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
