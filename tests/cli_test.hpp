// Runs the `caustica` program built with the tests (or any command) and captures what it prints.
#pragma once

#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <system_error>

#include <sys/wait.h>
#include <unistd.h>

namespace caustica::test {

struct RunResult {
    int exitCode = -1;
    std::string output;  // stdout and stderr together
};

// A shell command line, its stdout and stderr captured together.
inline RunResult runCommand(const std::string& commandLine) {
    const std::string command = commandLine + " 2>&1";
    RunResult result;
    FILE* pipe = ::popen(command.c_str(), "r");
    if (!pipe) return result;
    char buffer[4096];
    std::size_t n;
    while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) result.output.append(buffer, n);
    const int status = ::pclose(pipe);
    result.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return result;
}

// `caustica ARGUMENTS` through the shell (arguments are passed as written).
inline RunResult runCaustica(const std::string& arguments) {
    return runCommand(std::string("'") + CAUSTICA_BINARY + "' " + arguments);
}

// A folder of this test process's own, TMP/PREFIX-PID, made on the first call and removed with
// everything in it when the process exits.
inline const std::filesystem::path& processScratchDir(const std::string& prefix) {
    struct Scratch {
        std::filesystem::path path;
        explicit Scratch(const std::string& name)
            : path(std::filesystem::temp_directory_path() / (name + "-" + std::to_string(::getpid()))) {
            std::filesystem::create_directories(path);
        }
        ~Scratch() {
            std::error_code ignored;
            std::filesystem::remove_all(path, ignored);
        }
    };
    static std::map<std::string, std::unique_ptr<Scratch>> scratches;
    auto& scratch = scratches[prefix];
    if (!scratch) scratch = std::make_unique<Scratch>(prefix);
    return scratch->path;
}

}  // namespace caustica::test
