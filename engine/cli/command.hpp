// Subcommands of the `caustica` program register themselves here; main() only dispatches.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace caustica::cli {

// Adds its subcommand to `app` and returns the function to run when that subcommand was chosen;
// the function returns the process exit code, or -1 when its subcommand was not the one chosen.
using CommandSetup = std::function<std::function<int()>(CLI::App& app)>;

struct CommandEntry {
    int order;  // position in --help
    CommandSetup setup;
};

inline std::vector<CommandEntry>& commandRegistry() {
    static std::vector<CommandEntry> registry;
    return registry;
}

struct RegisterCommand {
    RegisterCommand(int order, CommandSetup setup) { commandRegistry().push_back({order, std::move(setup)}); }
};

// Exit codes shared by every subcommand.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // the work failed (device, I/O)
inline constexpr int kExitInvalid = 2;  // the input was invalid (scene errors, bad options)

}  // namespace caustica::cli
