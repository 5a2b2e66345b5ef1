// `caustica`: the command-line front end. Each subcommand lives in its own cmd_*.cpp.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <unistd.h>

#include <caustica/dsl/diagnostics.hpp>
#include <caustica/dsl/gltf.hpp>

#include "command.hpp"

namespace {

// The first argument when it is meant as a subcommand but names none (CLI11 would only say that a
// subcommand is required): the error, with the nearest subcommand when one is close. Empty otherwise.
std::string unknownCommand(CLI::App& app, int argc, char** argv) {
    if (argc < 2 || argv[1][0] == '-') return {};
    const std::string word = argv[1];
    std::vector<std::string> names;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
        if (sub->check_name(word)) return {};
        names.push_back(sub->get_name());
    }
    const std::string nearest = caustica::closestWord(word, names);
    if (!nearest.empty())
        return fmt::format("caustica: error: unknown command '{}': did you mean '{}'?", word, nearest);
    return fmt::format("caustica: error: unknown command '{}' (commands: {})", word, fmt::join(names, ", "));
}

// "reading models/city.glb:  42%" redrawn in place on a terminal while a large mesh model is read
// (the scene's validation reads them, whichever command loads the scene).
void showModelProgress() {
    if (!isatty(STDERR_FILENO)) return;
    caustica::setGltfProgress([](const std::string& path, double fraction) {
        const std::string line = fmt::format("reading {}: {:3.0f}%", path, 100.0 * fraction);
        if (fraction < 1.0) fmt::print(stderr, "\r{}", line);
        else fmt::print(stderr, "\r{}\r", std::string(line.size(), ' '));
        std::fflush(stderr);
    });
}

}  // namespace

int main(int argc, char** argv) {
    showModelProgress();
    using namespace caustica::cli;
    CLI::App app{"Caustica: interactive refraction and caustics of functionally defined objects"};
    app.set_version_flag("--version", std::string("caustica ") + CAUSTICA_VERSION);
    app.require_subcommand(1);

    auto& registry = commandRegistry();
    std::sort(registry.begin(), registry.end(), [](auto& a, auto& b) { return a.order < b.order; });
    std::vector<std::function<int()>> runs;
    for (auto& entry : registry) runs.push_back(entry.setup(app));

    if (const std::string unknown = unknownCommand(app, argc, argv); !unknown.empty()) {
        std::cerr << unknown << "\n";
        return kExitInvalid;
    }
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        int code = app.exit(e);
        return code == 0 ? kExitOk : kExitInvalid;
    }
    try {
        for (auto& run : runs) {
            if (!run) continue;
            // Each run function checks whether its own subcommand was chosen and returns -1 if not.
            int code = run();
            if (code >= 0) return code;
        }
    } catch (const std::exception& e) {
        std::cerr << "caustica: error: " << e.what() << "\n";
        return kExitFailure;
    }
    return kExitInvalid;
}
