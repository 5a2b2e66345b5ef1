// What `caustica gallery` keeps and shows: the manifest of a gallery directory (gallery.json,
// one entry per scene with the hash of what it was rendered from), its page (index.html), the
// parts of a sharded batch, and the thumbnails.
#pragma once

#include <array>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <caustica/image.hpp>

namespace caustica::cli::gallery {

inline constexpr const char* kManifestFile = "gallery.json";
inline constexpr const char* kPageFile = "index.html";
inline constexpr const char* kImageDir = "images";
inline constexpr const char* kThumbnailDir = "thumbs";

// Part `index` (1-based) of `count` parts of a batch: the scenes whose position in the batch,
// sorted by name and counted from 0, is index-1 modulo count.
struct Shard {
    int index = 1;
    int count = 1;
    std::string str() const;
    bool holds(std::size_t position) const { return int(position % std::size_t(count)) == index - 1; }
};

// "I/N" with 1 <= I <= N; nothing, and `error` saying why, otherwise.
std::optional<Shard> parseShard(const std::string& text, std::string& error);

// One scene of a gallery: where it came from, what it was rendered with and what came out.
struct Entry {
    std::string name;   // the file's stem; unique in a batch
    std::string file;   // the scene file as given
    std::string title;  // the first comment line, else the name
    std::string text;   // the scene file's text
    std::string hash;   // of the program, the settings and the text: equal means up to date
    bool ok = false;
    int exitCode = 0;   // when failed: kExitInvalid (the scene or an option) or kExitFailure (device, files)
    std::string error;  // when failed: the messages, one a line
    int width = 0, height = 0, slices = 0;
    std::string device;
    double gpuMs = -1.0;  // < 0: no timestamps
    double wallMs = 0.0;
    std::string renderedAt;                // UTC, ISO 8601
    std::string image, exr, thumbnail;     // relative to the gallery's directory

    std::array<const std::string*, 3> files() const { return {&image, &exr, &thumbnail}; }
};

struct Manifest {
    std::string program;               // "caustica VERSION (build HASH)"
    std::optional<Shard> shard;        // the part of the batch this directory holds, when sharded
    std::vector<std::string> batch;    // every scene name of the whole batch, sorted
    std::vector<Entry> entries;        // this directory's, in batch order
};

// Reads DIR/gallery.json; throws std::runtime_error naming the file and what is wrong.
Manifest readManifest(const std::filesystem::path& dir);
// Writes DIR/gallery.json through a temporary file, so that a stopped batch leaves a whole one.
void writeManifest(const std::filesystem::path& dir, const Manifest& manifest);
// Writes DIR/index.html: the grid of thumbnails, failed scenes with their errors.
void writePage(const std::filesystem::path& dir, const Manifest& manifest);

// The scene's title: its first comment line without the '#', else `fallback`.
std::string sceneTitle(std::string_view text, const std::string& fallback);
std::string escapeHtml(std::string_view text);

// `image` scaled to `width` pixels wide (height in proportion, at least 1), each pixel the
// area-weighted mean of the pixels it covers.
ImageRGBA thumbnail(const ImageRGBA& image, int width);

// kExitFailure when an entry failed on the device or a file, else kExitInvalid when one failed on
// its input, else kExitOk.
int exitCodeOf(const std::vector<Entry>& entries);

}  // namespace caustica::cli::gallery
