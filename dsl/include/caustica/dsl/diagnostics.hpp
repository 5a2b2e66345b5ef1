// Diagnostics of the scene language: located errors and warnings, and the exception that carries
// them out of the throwing entry points.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "caustica/dsl/scene.hpp"

namespace caustica {

struct Diagnostic {
    enum class Severity { Error, Warning };
    Severity severity = Severity::Error;
    FileLoc loc;  // line 0: the whole file; empty file name: no file at all
    std::string message;

    // "file:line:col: error: message" ("file: error: message" when line is 0,
    // "error: message" when there is no file name).
    std::string str() const;
    bool isError() const { return severity == Severity::Error; }
};

// At most this many errors are reported for one file; one more line says that the rest were left out.
inline constexpr int kMaxReportedErrors = 20;

// Collects diagnostics and stops keeping errors past the reporting limit.
class DiagnosticSink {
public:
    void error(const FileLoc& loc, std::string message);
    void warning(const FileLoc& loc, std::string message);
    void add(Diagnostic d);
    bool hasErrors() const { return errors_ > 0; }
    int errorCount() const { return errors_; }
    // Sorted by position (file-level diagnostics last) and cut to kMaxReportedErrors errors.
    std::vector<Diagnostic> finish() const;

private:
    std::vector<Diagnostic> items_;
    int errors_ = 0;
};

bool hasErrors(const std::vector<Diagnostic>& diagnostics);

// Thrown by the throwing entry points; what() is every error line joined by newlines.
class SceneError : public std::runtime_error {
public:
    explicit SceneError(std::vector<Diagnostic> diagnostics);
    const std::vector<Diagnostic>& diagnostics() const { return diagnostics_; }

private:
    std::vector<Diagnostic> diagnostics_;
};

// The known word closest to `word` (edit distance at most 2, or a third of its length), or "".
std::string closestWord(const std::string& word, const std::vector<std::string>& known);
// " (did you mean 'x'?)"-style suffix: "; did you mean 'x'?" or "".
std::string didYouMean(const std::string& word, const std::vector<std::string>& known);

}  // namespace caustica
