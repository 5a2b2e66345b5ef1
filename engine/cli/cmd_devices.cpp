// `caustica devices`: the Vulkan devices the loader finds, the one `render` picks by default
// marked with '*', and why a device cannot be used where it cannot.
#include <cstdio>

#include <fmt/format.h>

#include <caustica/vk/context.hpp>

#include "command.hpp"

namespace caustica::cli {

namespace {

int runDevices() {
    const auto devices = vk::listDevices();
    if (devices.empty()) {
        fmt::print(stderr, "caustica devices: no Vulkan devices found (is a Vulkan driver installed?)\n");
        return kExitFailure;
    }
    const int preferred = vk::preferredDevice(devices);
    for (std::size_t i = 0; i < devices.size(); ++i)
        fmt::print("{} {}\n", int(i) == preferred ? '*' : ' ', vk::describe(devices[i]));
    std::fflush(stdout);
    return kExitOk;
}

const RegisterCommand registerDevices(90, [](CLI::App& app) -> std::function<int()> {
    CLI::App* sub = app.add_subcommand("devices", "List the Vulkan devices ('*': the default for render)");
    return [sub]() { return sub->parsed() ? runDevices() : -1; };
});

}  // namespace

}  // namespace caustica::cli
