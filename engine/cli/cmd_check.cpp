// `caustica check SCENE...`: parse and validate scene files; only diagnostics are printed.
#include <iostream>
#include <memory>

#include <caustica/dsl/parser.hpp>

#include "command.hpp"

namespace caustica::cli {
namespace {

const RegisterCommand registerCheck(10, [](CLI::App& app) -> std::function<int()> {
    auto* cmd = app.add_subcommand("check", "Parse and validate scene files; print only their errors and warnings");
    auto files = std::make_shared<std::vector<std::string>>();
    cmd->add_option("scene", *files, "Scene files to check")->required();
    cmd->set_version_flag("--version", std::string("caustica ") + CAUSTICA_VERSION);
    cmd->footer("The glTF models of the scenes' `mesh` statements are read and checked too.\n"
                "Exit status: 0 when every file is valid (warnings allowed), 2 when any has an error.");
    return [cmd, files]() -> int {
        if (!cmd->parsed()) return -1;
        bool valid = true;
        for (auto& path : *files) {
            LoadResult result = loadSceneFile(path);
            for (auto& d : result.diagnostics) std::cerr << d.str() << '\n';
            valid = valid && result.ok();
        }
        return valid ? kExitOk : kExitInvalid;
    };
});

}  // namespace
}  // namespace caustica::cli
