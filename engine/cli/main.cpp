// `caustica`: the command-line front end. Each subcommand lives in its own cmd_*.cpp.
#include <algorithm>
#include <exception>
#include <iostream>

#include "command.hpp"

int main(int argc, char** argv) {
    using namespace caustica::cli;
    CLI::App app{"Caustica: interactive refraction and caustics of functionally defined objects"};
    app.set_version_flag("--version", std::string("caustica ") + CAUSTICA_VERSION);
    app.require_subcommand(1);

    auto& registry = commandRegistry();
    std::sort(registry.begin(), registry.end(), [](auto& a, auto& b) { return a.order < b.order; });
    std::vector<std::function<int()>> runs;
    for (auto& entry : registry) runs.push_back(entry.setup(app));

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
