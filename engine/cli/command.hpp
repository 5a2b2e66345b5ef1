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

// Checks of numeric options whose messages say the bound ("must be above 0, not -3"), where
// CLI11's PositiveNumber and NonNegativeNumber print a range up to the largest double.
inline CLI::Validator numberAbove(double bound, bool inclusive) {
    return CLI::Validator(
        [bound, inclusive](std::string& text) -> std::string {
            double value = 0.0;
            if (!CLI::detail::lexical_cast(text, value)) return "not a number: " + text;
            if (inclusive ? value >= bound : value > bound) return {};
            return std::string("must be ") + (inclusive ? "at least " : "above ") + CLI::detail::to_string(bound) +
                   ", not " + text;
        },
        inclusive ? "NUMBER >= 0" : "NUMBER > 0");
}
inline CLI::Validator positiveNumber() { return numberAbove(0.0, false); }
inline CLI::Validator nonNegativeNumber() { return numberAbove(0.0, true); }

// Exit codes shared by every subcommand.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // the work failed (device, I/O)
inline constexpr int kExitInvalid = 2;  // the input was invalid (scene errors, bad options)

}  // namespace caustica::cli
