#include "caustica/dsl/diagnostics.hpp"

#include <algorithm>

#include <fmt/format.h>

namespace caustica {

std::string Diagnostic::str() const {
    const char* kind = severity == Severity::Error ? "error" : "warning";
    if (loc.file.empty()) return fmt::format("{}: {}", kind, message);
    if (loc.line <= 0) return fmt::format("{}: {}: {}", loc.file, kind, message);
    return fmt::format("{}:{}:{}: {}: {}", loc.file, loc.line, loc.column, kind, message);
}

namespace {
// Past this many, further diagnostics are not even kept (garbage input can produce millions).
constexpr int kMaxKept = 500;
}  // namespace

void DiagnosticSink::error(const FileLoc& loc, std::string message) {
    add({Diagnostic::Severity::Error, loc, std::move(message)});
}

void DiagnosticSink::warning(const FileLoc& loc, std::string message) {
    add({Diagnostic::Severity::Warning, loc, std::move(message)});
}

void DiagnosticSink::add(Diagnostic d) {
    if (d.isError()) ++errors_;
    if (static_cast<int>(items_.size()) < kMaxKept) items_.push_back(std::move(d));
}

std::vector<Diagnostic> DiagnosticSink::finish() const {
    std::vector<Diagnostic> sorted = items_;
    std::stable_sort(sorted.begin(), sorted.end(), [](const Diagnostic& a, const Diagnostic& b) {
        auto key = [](const Diagnostic& d) {
            int line = d.loc.line <= 0 ? (1 << 30) : d.loc.line;
            return std::pair(line, d.loc.column);
        };
        return key(a) < key(b);
    });
    std::vector<Diagnostic> out;
    int errors = 0;
    for (auto& d : sorted) {
        if (d.isError()) {
            if (errors == kMaxReportedErrors) continue;
            ++errors;
        }
        out.push_back(d);
    }
    if (errors_ > kMaxReportedErrors) {
        FileLoc where;
        if (!out.empty()) where.file = out.front().loc.file;
        out.push_back({Diagnostic::Severity::Error, where,
                       fmt::format("too many errors ({}); only the first {} are shown", errors_,
                                   kMaxReportedErrors)});
    }
    return out;
}

bool hasErrors(const std::vector<Diagnostic>& diagnostics) {
    return std::any_of(diagnostics.begin(), diagnostics.end(), [](auto& d) { return d.isError(); });
}

namespace {
std::string joinErrors(const std::vector<Diagnostic>& diagnostics) {
    std::string s;
    for (auto& d : diagnostics) {
        if (!d.isError()) continue;
        if (!s.empty()) s += '\n';
        s += d.str();
    }
    return s.empty() ? std::string("invalid scene") : s;
}

std::size_t editDistance(const std::string& a, const std::string& b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diag = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            std::size_t up = row[j];
            std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + cost});
            diag = up;
        }
    }
    return row[b.size()];
}
}  // namespace

SceneError::SceneError(std::vector<Diagnostic> diagnostics)
    : std::runtime_error(joinErrors(diagnostics)), diagnostics_(std::move(diagnostics)) {}

std::string closestWord(const std::string& word, const std::vector<std::string>& known) {
    if (word.size() > 64) return {};
    std::string best;
    std::size_t bestDistance = static_cast<std::size_t>(-1);
    for (auto& k : known) {
        std::size_t d = editDistance(word, k);
        if (d < bestDistance) {
            bestDistance = d;
            best = k;
        }
    }
    std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
    if (best.empty() || bestDistance > limit || bestDistance >= std::max(word.size(), best.size()))
        return {};
    return best;
}

std::string didYouMean(const std::string& word, const std::vector<std::string>& known) {
    std::string best = closestWord(word, known);
    return best.empty() ? std::string() : fmt::format("; did you mean '{}'?", best);
}

}  // namespace caustica
