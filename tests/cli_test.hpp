// Runs the `caustica` program built with the tests (or any command) and captures what it prints.
#pragma once

#include <cstdio>
#include <string>

#include <sys/wait.h>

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

}  // namespace caustica::test
