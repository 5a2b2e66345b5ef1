#include "gallery.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "command.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace caustica::cli::gallery {

std::string Shard::str() const { return fmt::format("{}/{}", index, count); }

std::optional<Shard> parseShard(const std::string& text, std::string& error) {
    const auto slash = text.find('/');
    auto number = [](std::string_view s, int& value) {
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
        return !s.empty() && ec == std::errc() && end == s.data() + s.size();
    };
    Shard shard;
    if (slash == std::string::npos || !number(std::string_view(text).substr(0, slash), shard.index) ||
        !number(std::string_view(text).substr(slash + 1), shard.count)) {
        error = fmt::format("'{}' is not I/N (part I of N, e.g. 2/4)", text);
        return std::nullopt;
    }
    if (shard.count < 1) {
        error = fmt::format("'{}': the number of parts N must be at least 1", text);
        return std::nullopt;
    }
    if (shard.index < 1 || shard.index > shard.count) {
        error = fmt::format("'{}': the part I must be from 1 to {}", text, shard.count);
        return std::nullopt;
    }
    return shard;
}

// Manifest ------------------------------------------------------------------------------------

namespace {

json toJson(const Entry& e) {
    return {{"name", e.name},
            {"file", e.file},
            {"title", e.title},
            {"text", e.text},
            {"hash", e.hash},
            {"ok", e.ok},
            {"exit_code", e.exitCode},
            {"error", e.error},
            {"width", e.width},
            {"height", e.height},
            {"slices", e.slices},
            {"device", e.device},
            {"gpu_ms", e.gpuMs},
            {"wall_ms", e.wallMs},
            {"rendered_at", e.renderedAt},
            {"image", e.image},
            {"exr", e.exr},
            {"thumbnail", e.thumbnail}};
}

Entry entryFromJson(const json& j) {
    Entry e;
    e.name = j.at("name").get<std::string>();
    e.file = j.at("file").get<std::string>();
    e.title = j.at("title").get<std::string>();
    e.text = j.at("text").get<std::string>();
    e.hash = j.at("hash").get<std::string>();
    e.ok = j.at("ok").get<bool>();
    e.exitCode = j.at("exit_code").get<int>();
    e.error = j.at("error").get<std::string>();
    e.width = j.at("width").get<int>();
    e.height = j.at("height").get<int>();
    e.slices = j.at("slices").get<int>();
    e.device = j.at("device").get<std::string>();
    e.gpuMs = j.at("gpu_ms").get<double>();
    e.wallMs = j.at("wall_ms").get<double>();
    e.renderedAt = j.at("rendered_at").get<std::string>();
    e.image = j.at("image").get<std::string>();
    e.exr = j.at("exr").get<std::string>();
    e.thumbnail = j.at("thumbnail").get<std::string>();
    if (e.name.empty()) throw std::runtime_error("an entry has no name");
    // The files are named relative to the gallery; nothing may point outside it.
    for (const std::string* path : {&e.image, &e.exr, &e.thumbnail}) {
        const fs::path p(*path);
        if (p.is_absolute() || std::find(p.begin(), p.end(), "..") != p.end())
            throw std::runtime_error(fmt::format("entry '{}': '{}' is outside the gallery", e.name, *path));
    }
    return e;
}

void writeAtomically(const fs::path& path, const std::string& bytes) {
    const fs::path temporary = path.string() + ".tmp";
    {
        std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
        out << bytes;
        out.close();
        if (!out) throw std::runtime_error("cannot write " + temporary.string());
    }
    std::error_code ec;
    fs::rename(temporary, path, ec);
    if (ec) throw std::runtime_error(fmt::format("cannot write {}: {}", path.string(), ec.message()));
}

}  // namespace

Manifest readManifest(const fs::path& dir) {
    const fs::path path = dir / kManifestFile;
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error(fmt::format("{}: no gallery here (cannot read it)", path.string()));
    Manifest m;
    try {
        const json j = json::parse(in);
        m.program = j.at("program").get<std::string>();
        if (!j.at("shard").is_null()) {
            std::string error;
            auto shard = parseShard(j.at("shard").get<std::string>(), error);
            if (!shard) throw std::runtime_error("shard " + error);
            m.shard = *shard;
        }
        for (const auto& name : j.at("batch")) m.batch.push_back(name.get<std::string>());
        for (const auto& entry : j.at("entries")) m.entries.push_back(entryFromJson(entry));
    } catch (const json::exception& e) {
        throw std::runtime_error(fmt::format("{}: not a gallery manifest: {}", path.string(), e.what()));
    } catch (const std::runtime_error& e) {
        throw std::runtime_error(fmt::format("{}: not a gallery manifest: {}", path.string(), e.what()));
    }
    return m;
}

void writeManifest(const fs::path& dir, const Manifest& manifest) {
    json entries = json::array();
    for (const Entry& e : manifest.entries) entries.push_back(toJson(e));
    const json j = {{"program", manifest.program},
                    {"shard", manifest.shard ? json(manifest.shard->str()) : json(nullptr)},
                    {"batch", manifest.batch},
                    {"entries", entries}};
    writeAtomically(dir / kManifestFile, j.dump(2) + "\n");
}

// Page ----------------------------------------------------------------------------------------

std::string escapeHtml(std::string_view text) {
    std::string out;
    out.reserve(text.size());
    for (char c : text) {
        switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            case '\'': out += "&#39;"; break;
            default: out += c;
        }
    }
    return out;
}

std::string sceneTitle(std::string_view text, const std::string& fallback) {
    std::size_t start = 0;
    while (start < text.size()) {
        std::size_t end = text.find('\n', start);
        if (end == std::string_view::npos) end = text.size();
        std::string_view line = text.substr(start, end - start);
        start = end + 1;
        const auto first = line.find_first_not_of(" \t\r");
        if (first == std::string_view::npos || line[first] != '#') continue;
        line = line.substr(first);
        line.remove_prefix(std::min(line.find_first_not_of("# \t"), line.size()));
        while (!line.empty() && (line.back() == ' ' || line.back() == '\t' || line.back() == '\r')) line.remove_suffix(1);
        if (!line.empty()) return std::string(line);
    }
    return fallback;
}

namespace {

constexpr const char* kStyle = R"(
body { background: #f4f1ea; color: #1d1d1f; font-family: sans-serif; margin: 24px; }
h1 { font-size: 22px; margin: 0 0 4px 0; }
p.summary { margin: 0 0 20px 0; color: #555; }
.grid { display: grid; grid-template-columns: repeat(auto-fill, 274px); gap: 20px; align-items: start; }
.card { box-sizing: border-box; width: 274px; background: #ffffff; border: 1px solid #d8d4ca; padding: 8px; }
.card.failed { border-color: #b3261e; }
.card img { display: block; width: 256px; height: auto; }
.card h2 { font-size: 14px; margin: 8px 0 2px 0; }
.card .file { font-family: monospace; font-size: 12px; color: #666; margin: 0 0 6px 0; }
.card table { font-size: 12px; border-collapse: collapse; }
.card td { padding: 0 8px 0 0; vertical-align: top; }
.card td:first-child { white-space: nowrap; color: #555; }
.card .links { font-size: 12px; margin: 6px 0; }
.card .error { color: #b3261e; font-family: monospace; font-size: 12px; white-space: pre-wrap; margin: 0; }
.card .noimage { width: 256px; height: 96px; background: #f6dcd9; color: #b3261e; display: flex;
                 align-items: center; justify-content: center; font-weight: bold; }
details { font-size: 12px; }
details pre { white-space: pre-wrap; word-break: break-all; background: #f7f7f5; padding: 4px; margin: 4px 0 0 0; }
)";

// A relative path as a URL: every byte but unreserved ones and '/' percent-encoded (scene names
// may hold spaces, '#' or '?').
std::string urlPath(std::string_view path) {
    std::string out;
    for (unsigned char c : path) {
        if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~' || c == '/') out += char(c);
        else out += fmt::format("%{:02X}", c);
    }
    return out;
}

std::string milliseconds(double ms) { return ms < 0.0 ? std::string("n/a") : fmt::format("{:.1f} ms", ms); }

std::string card(const Entry& e) {
    std::string html = fmt::format("<div class=\"card{}\" id=\"scene-{}\">\n", e.ok ? "" : " failed", escapeHtml(e.name));
    if (e.ok)
        html += fmt::format("<a href=\"{}\"><img src=\"{}\" alt=\"{}\"></a>\n", urlPath(e.image),
                            urlPath(e.thumbnail), escapeHtml(e.name));
    else
        html += "<div class=\"noimage\">failed</div>\n";
    html += fmt::format("<h2>{}</h2>\n<p class=\"file\">{}</p>\n", escapeHtml(e.title),
                        escapeHtml(fs::path(e.file).filename().string()));
    if (e.ok) {
        html += "<table>\n";
        html += fmt::format("<tr><td>size</td><td>{}x{}</td></tr>\n", e.width, e.height);
        html += fmt::format("<tr><td>slices</td><td>{}</td></tr>\n", e.slices);
        html += fmt::format("<tr><td>device</td><td>{}</td></tr>\n", escapeHtml(e.device));
        html += fmt::format("<tr><td>GPU time</td><td>{}</td></tr>\n", milliseconds(e.gpuMs));
        html += fmt::format("<tr><td>wall time</td><td>{}</td></tr>\n", milliseconds(e.wallMs));
        html += fmt::format("<tr><td>rendered</td><td>{}</td></tr>\n", escapeHtml(e.renderedAt));
        html += "</table>\n";
        html += fmt::format("<p class=\"links\"><a href=\"{}\">PNG</a> &middot; <a href=\"{}\">EXR</a></p>\n",
                            urlPath(e.image), urlPath(e.exr));
    } else {
        html += fmt::format("<pre class=\"error\">{}</pre>\n", escapeHtml(e.error));
    }
    html += fmt::format("<details><summary>scene</summary><pre>{}</pre></details>\n", escapeHtml(e.text));
    html += "</div>\n";
    return html;
}

}  // namespace

void writePage(const fs::path& dir, const Manifest& manifest) {
    const std::size_t failed =
        std::size_t(std::count_if(manifest.entries.begin(), manifest.entries.end(), [](const Entry& e) { return !e.ok; }));
    std::string html = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
    html += "<title>Caustica gallery</title>\n<style>" + std::string(kStyle) + "</style>\n</head>\n<body>\n";
    html += "<h1>Caustica gallery</h1>\n";
    html += fmt::format("<p class=\"summary\">{} scene{}{}{} &middot; {}</p>\n", manifest.entries.size(),
                        manifest.entries.size() == 1 ? "" : "s", failed ? fmt::format(", {} failed", failed) : "",
                        manifest.shard ? fmt::format(" &middot; part {} of the batch", manifest.shard->str()) : "",
                        escapeHtml(manifest.program));
    html += "<div class=\"grid\">\n";
    for (const Entry& e : manifest.entries) html += card(e);
    html += "</div>\n</body>\n</html>\n";
    writeAtomically(dir / kPageFile, html);
}

// Thumbnails ----------------------------------------------------------------------------------

ImageRGBA thumbnail(const ImageRGBA& image, int width) {
    if (image.width <= 0 || image.height <= 0 || width <= 0) return {};
    return resizeImage(image, width, std::max(1, int(std::lround(double(image.height) * width / image.width))));
}

int exitCodeOf(const std::vector<Entry>& entries) {
    int code = kExitOk;
    for (const Entry& e : entries) {
        if (e.ok) continue;
        if (e.exitCode == kExitFailure) return kExitFailure;
        code = kExitInvalid;
    }
    return code;
}

}  // namespace caustica::cli::gallery
