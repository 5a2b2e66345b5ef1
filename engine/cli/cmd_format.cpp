// `caustica format SCENE`: print a scene file in canonical form on stdout.
#include <iostream>
#include <memory>

#include <caustica/dsl/format.hpp>
#include <caustica/dsl/parser.hpp>

#include "command.hpp"

namespace caustica::cli {
namespace {

const RegisterCommand registerFormat(20, [](CLI::App& app) -> std::function<int()> {
    auto* cmd = app.add_subcommand(
        "format", "Print a scene in canonical form: fixed order, two-space indent, exact numbers, no comments");
    auto file = std::make_shared<std::string>();
    cmd->add_option("scene", *file, "Scene file to format")->required();
    cmd->set_version_flag("--version", std::string("caustica ") + CAUSTICA_VERSION);
    cmd->footer("Exit status: 0 on success, 2 when the scene has errors (printed on stderr, nothing on stdout).");
    return [cmd, file]() -> int {
        if (!cmd->parsed()) return -1;
        std::string bytes, error;
        if (!readSceneFile(*file, bytes, error)) {
            std::cerr << Diagnostic{Diagnostic::Severity::Error, FileLoc{}, error}.str() << '\n';
            return kExitInvalid;
        }
        SyntaxTree tree = parseSyntax(bytes, *file);
        tree.directory = sceneDirectory(*file);
        LoadResult result = buildScene(tree);
        for (auto& d : result.diagnostics) std::cerr << d.str() << '\n';
        if (!result.ok()) return kExitInvalid;
        std::cout << formatSyntax(tree);
        return kExitOk;
    };
});

}  // namespace
}  // namespace caustica::cli
