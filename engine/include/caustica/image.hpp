// Linear RGBA float images and their files (OpenImageIO).
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace caustica {

// Row-major, top row first, 4 floats (linear RGB + alpha) per pixel.
struct ImageRGBA {
    int width = 0;
    int height = 0;
    std::vector<float> pixels;

    ImageRGBA() = default;
    ImageRGBA(int w, int h) : width(w), height(h), pixels(std::size_t(w) * std::size_t(h) * 4, 0.0f) {}
    float* at(int x, int y) { return &pixels[(std::size_t(y) * width + x) * 4]; }
    const float* at(int x, int y) const { return &pixels[(std::size_t(y) * width + x) * 4]; }
};

class ImageIoError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// A file format writeImage writes: its extension (lower case, with the dot; matched in any case),
// whether it keeps linear floats (else 8-bit sRGB) and how many channels it stores (3: no alpha).
struct ImageFormat {
    const char* extension;
    bool linear;
    int channels;
};
const std::vector<ImageFormat>& writableImageFormats();
// ".exr, .hdr, .pfm (linear floats); .png, ... (8-bit sRGB)", for help texts and errors.
std::string describeWritableImageFormats();

// Writes by extension, one of writableImageFormats(): .exr, .hdr and .pfm keep linear floats; .png,
// .jpg, .tif and the others are tone-mapped to 8-bit sRGB. The file is written to a temporary name
// beside the target and renamed, so an interrupted write never leaves a truncated image under the
// final name. Throws ImageIoError naming `path` (an unknown extension: with the extensions that work).
void writeImage(const std::string& path, const ImageRGBA& image);
// The check of `path`'s extension that writeImage makes first, for a program to make before it
// renders: throws ImageIoError when writeImage would not know the format.
void checkImageExtension(const std::string& path);

// Reads any format OpenImageIO knows into linear RGBA floats (sRGB 8-bit files are linearised).
ImageRGBA readImage(const std::string& path);

// `image` resampled to width x height by OpenImageIO, each pixel the mean of the area it covers
// (a box filter: no ringing around bright caustics). Empty for an empty image or size.
ImageRGBA resizeImage(const ImageRGBA& image, int width, int height);

}  // namespace caustica
