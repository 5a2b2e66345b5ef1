#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <fmt/format.h>

#include "caustica/dsl/parser.hpp"

namespace caustica {

bool readSceneFile(const std::string& path, std::string& bytes, std::string& error) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
        error = fmt::format("cannot open '{}': {}", path, std::strerror(EISDIR));
        return false;
    }
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) {
        error = fmt::format("cannot open '{}': {}", path, std::strerror(errno));
        return false;
    }
    bytes.clear();
    char buffer[65536];
    while (true) {
        std::size_t n = std::fread(buffer, 1, sizeof buffer, f);
        bytes.append(buffer, n);
        if (bytes.size() > kMaxSceneFileBytes) {
            std::fclose(f);
            error = fmt::format("cannot read '{}': file too large (more than {} MiB)", path, kMaxSceneFileBytes >> 20);
            return false;
        }
        if (n < sizeof buffer) break;
    }
    bool failed = std::ferror(f);
    int err = errno;
    std::fclose(f);
    if (failed) {
        error = fmt::format("cannot read '{}': {}", path, std::strerror(err));
        return false;
    }
    return true;
}

LoadResult parseSceneText(std::string_view text, const std::string& filename) {
    SyntaxTree tree = parseSyntax(text, filename);
    tree.directory = sceneDirectory(filename);
    return buildScene(tree);
}

LoadResult loadSceneFile(const std::string& path) {
    std::string bytes, error;
    if (!readSceneFile(path, bytes, error)) {
        LoadResult r;
        r.diagnostics.push_back({Diagnostic::Severity::Error, FileLoc{}, error});
        return r;
    }
    SyntaxTree tree = parseSyntax(bytes, path);
    tree.directory = sceneDirectory(path);
    return buildScene(tree);
}

Scene parseScene(std::string_view text, const std::string& filename) {
    LoadResult r = parseSceneText(text, filename);
    if (!r.ok()) throw SceneError(std::move(r.diagnostics));
    return std::move(*r.scene);
}

Scene loadScene(const std::string& path) {
    LoadResult r = loadSceneFile(path);
    if (!r.ok()) throw SceneError(std::move(r.diagnostics));
    return std::move(*r.scene);
}

}  // namespace caustica
