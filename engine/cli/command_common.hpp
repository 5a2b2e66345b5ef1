// What the rendering subcommands share: loading a scene with its command-line overrides, opening
// the Vulkan context, and turning validation messages into an exit code.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <caustica/dsl/ast.hpp>
#include <caustica/dsl/overrides.hpp>
#include <caustica/dsl/scene.hpp>
#include <caustica/vk/context.hpp>

namespace caustica::cli {

// --width, --height and --slices (as render.width, ... labelled "--width 64") and then every --set
// (any scene path: caustica/dsl/overrides.hpp), in that order.
std::vector<Override> commandOverrides(std::optional<int> width, std::optional<int> height, std::optional<int> slices,
                                       const std::vector<std::string>& sets);

// Loads `path` with commandOverrides(...) applied to its syntax tree before validation, and prints
// its diagnostics (an override's errors start with the argument: `--set camera.fov=200: error: ...`).
// Returns nothing when the scene or an override is invalid (the command exits with kExitInvalid).
// `source`, when given, receives the syntax tree with the overrides applied (what the viewer saves);
// `errors`, when given, what was printed, one message a line.
std::optional<Scene> loadSceneWithOverrides(const std::string& command, const std::string& path,
                                            std::optional<int> width, std::optional<int> height,
                                            std::optional<int> slices, const std::vector<std::string>& sets,
                                            SyntaxTree* source = nullptr, std::string* errors = nullptr);

// The sample scenes, samples/*.scene of the working directory or else of the source tree, sorted.
std::vector<std::string> sampleScenes();
// The paper's figures among them (samples/fig*.scene): what bench and report measure by default,
// where the whole gallery would take half an hour or more.
std::vector<std::string> paperSampleScenes();

// A file's bytes; throws std::runtime_error("cannot read PATH").
std::string readFileBytes(const std::string& path);

// FNV-1a (64 bits) of `bytes` as 16 hex digits: names cached results by their inputs.
std::string contentHash(const std::string& bytes);

// Opens the context on `device` (empty: automatic) and prints the device unless `quiet`. On
// failure prints why (also into `error` when given), sets `exitCode` (kExitInvalid when the
// requested device does not exist) and returns null.
std::unique_ptr<vk::Context> openContext(const std::string& command, const std::string& device, bool validate,
                                         bool quiet, int& exitCode, std::string* error = nullptr);

// kExitOk, or kExitFailure after printing every message the validation layer reported.
int validationExitCode(const std::string& command, const vk::Context& context);

}  // namespace caustica::cli
