// Image files through OpenImageIO.
//
// Writing, by the extensions of writableImageFormats(): .exr, .hdr and .pfm keep the linear floats
// (32-bit float; RGBA in EXR, RGB in the others, which have no alpha; PFM is written here, as
// OpenImageIO writes no float PFM). The others are written as 8 bits per channel: each linear
// colour value is scaled by an exposure of 1, clamped to [0, 1] (NaN becomes 0) and encoded with
// the sRGB transfer function; alpha is clamped and stored linearly, unassociated. JPEG and PPM,
// which have no alpha, get RGB only. The bytes go to `<dir>/.<stem>.tmp-<pid>.<ext>` first and are
// renamed onto the target, so the final name only ever holds a complete image; errors name the
// target, never the temporary file.
//
// Reading: any format OpenImageIO reads, as float RGBA. Integer-typed files (8 and 16 bits) are
// taken as sRGB-encoded unless the file itself declares a linear colour space, and are linearised
// with the inverse sRGB curve; floating-point files are taken as linear. Alpha is never decoded.
#include <caustica/image.hpp>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

#include <fmt/format.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

namespace caustica {

namespace {

namespace fs = std::filesystem;

std::string lowerExtension(const fs::path& path) {
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    return ext;
}

const ImageFormat* formatOf(const std::string& ext) {
    for (const ImageFormat& f : writableImageFormats())
        if (ext == f.extension) return &f;
    return nullptr;
}

// The sRGB transfer function (IEC 61966-2-1), linear [0, 1] -> encoded [0, 1].
float srgbEncode(float linear) {
    if (linear <= 0.0031308f) return 12.92f * linear;
    return 1.055f * std::pow(linear, 1.0f / 2.4f) - 0.055f;
}

// Its inverse, encoded [0, 1] -> linear [0, 1].
float srgbDecode(float encoded) {
    if (encoded <= 0.04045f) return encoded / 12.92f;
    return std::pow((encoded + 0.055f) / 1.055f, 2.4f);
}

// Clamps to [0, 1]; NaN goes to 0, +inf to 1.
float clampUnit(float x) {
    if (!(x > 0.0f)) return 0.0f;
    return x < 1.0f ? x : 1.0f;
}

std::uint8_t toByte(float unit) { return static_cast<std::uint8_t>(std::lround(unit * 255.0f)); }

std::string oiioMessage(const std::string& message) {
    return message.empty() ? std::string("unknown OpenImageIO error") : message;
}

// OpenImageIO's message about the temporary file, told of the target instead.
std::string oiioMessage(std::string message, const fs::path& temp, const std::string& target) {
    message = oiioMessage(message);
    const std::string name = temp.string();
    for (std::size_t at = message.find(name); at != std::string::npos; at = message.find(name, at + target.size()))
        message.replace(at, name.size(), target);
    return message;
}

// PFM: "PF", the size, the scale whose sign gives the byte order (negative: little-endian), then
// the RGB floats in the machine's order, rows from the bottom up.
bool writePfm(const fs::path& path, const ImageRGBA& image) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) return false;
    out << "PF\n"
        << image.width << " " << image.height << "\n"
        << (std::endian::native == std::endian::little ? "-1.0" : "1.0") << "\n";
    std::vector<float> row(std::size_t(image.width) * 3);
    for (int y = image.height - 1; y >= 0; --y) {
        for (int x = 0; x < image.width; ++x)
            for (int c = 0; c < 3; ++c) row[std::size_t(x) * 3 + std::size_t(c)] = image.at(x, y)[c];
        out.write(reinterpret_cast<const char*>(row.data()), std::streamsize(row.size() * sizeof(float)));
    }
    out.close();
    return bool(out);
}

// Removes the temporary file unless released; every early exit of writeImage passes through it.
struct TempFileGuard {
    fs::path path;
    bool armed = true;
    ~TempFileGuard() {
        if (!armed) return;
        std::error_code ec;
        fs::remove(path, ec);
    }
};

}  // namespace

const std::vector<ImageFormat>& writableImageFormats() {
    static const std::vector<ImageFormat> formats = {
        {".exr", true, 4},  {".hdr", true, 3},  {".pfm", true, 3},  {".png", false, 4},
        {".tif", false, 4}, {".tiff", false, 4}, {".jpg", false, 3}, {".jpeg", false, 3},
        {".bmp", false, 4}, {".tga", false, 4}, {".ppm", false, 3},
    };
    return formats;
}

std::string describeWritableImageFormats() {
    std::string linear, srgb;
    for (const ImageFormat& f : writableImageFormats()) {
        std::string& list = f.linear ? linear : srgb;
        list += (list.empty() ? "" : ", ") + std::string(f.extension);
    }
    return fmt::format("{} (linear floats); {} (8-bit sRGB)", linear, srgb);
}

void checkImageExtension(const std::string& path) {
    const fs::path target(path);
    if (target.extension().empty())
        throw ImageIoError(fmt::format("cannot write {}: no extension to choose a format from: {}", path,
                                       describeWritableImageFormats()));
    if (!formatOf(lowerExtension(target)))
        throw ImageIoError(fmt::format("cannot write {}: unknown image format '{}', not one of {}", path,
                                       target.extension().string(), describeWritableImageFormats()));
}

void writeImage(const std::string& path, const ImageRGBA& image) {
    if (image.width <= 0 || image.height <= 0 ||
        image.pixels.size() != std::size_t(image.width) * std::size_t(image.height) * 4) {
        throw ImageIoError(fmt::format("cannot write {}: invalid image of {}x{} with {} floats", path,
                                       image.width, image.height, image.pixels.size()));
    }
    const fs::path target(path);
    if (target.filename().empty()) throw ImageIoError(fmt::format("cannot write {}: no file name", path));
    checkImageExtension(path);
    const std::string ext = lowerExtension(target);
    const ImageFormat* format = formatOf(ext);

    const fs::path dir = target.parent_path();
    if (!dir.empty()) {
        std::error_code ec;
        fs::create_directories(dir, ec);
        if (ec) {
            throw ImageIoError(fmt::format("cannot write {}: cannot create directory {}: {}", path, dir.string(),
                                           ec.message()));
        }
    }
    const fs::path temp =
        dir / fmt::format(".{}.tmp-{}{}", target.stem().string(), static_cast<long>(::getpid()),
                          target.extension().string());

    // The temporary file is made here first, so that a directory that takes no files is told with
    // the system's reason.
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) {
        const std::string reason = std::strerror(errno);
        throw ImageIoError(fmt::format("cannot write {}: cannot create a file in {}: {}", path,
                                       dir.empty() ? std::string(".") : dir.string(), reason));
    }
    ::close(fd);
    TempFileGuard guard{temp};
    auto moveIntoPlace = [&] {
        std::error_code ec;
        fs::rename(temp, target, ec);
        if (ec)
            throw ImageIoError(fmt::format("cannot write {}: cannot rename temporary file: {}", path, ec.message()));
        guard.armed = false;
    };
    if (ext == ".pfm") {
        errno = 0;
        if (!writePfm(temp, image))
            throw ImageIoError(fmt::format("cannot write {}: {}", path, errno ? std::strerror(errno) : "write failed"));
        moveIntoPlace();
        return;
    }

    auto out = OIIO::ImageOutput::create(temp.string());
    if (!out) throw ImageIoError(fmt::format("cannot write {}: {}", path, oiioMessage(OIIO::geterror(), temp, path)));

    const std::size_t count = std::size_t(image.width) * std::size_t(image.height);
    bool ok = false;
    const int channels = format->channels;
    if (format->linear) {
        OIIO::ImageSpec spec(image.width, image.height, channels, OIIO::TypeDesc::FLOAT);
        if (channels == 4) spec.alpha_channel = 3;
        spec.attribute("oiio:ColorSpace", "Linear");
        if (!out->open(temp.string(), spec)) {
            throw ImageIoError(fmt::format("cannot write {}: {}", path, oiioMessage(out->geterror(), temp, path)));
        }
        if (channels == 4) {
            ok = out->write_image(OIIO::TypeDesc::FLOAT, image.pixels.data());
        } else {
            ok = out->write_image(OIIO::TypeDesc::FLOAT, image.pixels.data(), 4 * sizeof(float));
        }
    } else {
        std::vector<std::uint8_t> bytes(count * channels);
        for (std::size_t i = 0; i < count; ++i) {
            const float* p = &image.pixels[i * 4];
            for (int c = 0; c < 3; ++c) bytes[i * channels + c] = toByte(srgbEncode(clampUnit(p[c] * 1.0f)));
            if (channels == 4) bytes[i * channels + 3] = toByte(clampUnit(p[3]));
        }
        OIIO::ImageSpec spec(image.width, image.height, channels, OIIO::TypeDesc::UINT8);
        if (channels == 4) spec.alpha_channel = 3;
        spec.attribute("oiio:ColorSpace", "sRGB");
        spec.attribute("oiio:UnassociatedAlpha", 1);  // store alpha as given, without premultiplying
        if (ext == ".jpg" || ext == ".jpeg") spec.attribute("Compression", "jpeg:95");
        if (!out->open(temp.string(), spec)) {
            throw ImageIoError(fmt::format("cannot write {}: {}", path, oiioMessage(out->geterror(), temp, path)));
        }
        ok = out->write_image(OIIO::TypeDesc::UINT8, bytes.data());
    }
    if (!ok) {
        std::string message = oiioMessage(out->geterror(), temp, path);
        out->close();
        throw ImageIoError(fmt::format("cannot write {}: {}", path, message));
    }
    if (!out->close())
        throw ImageIoError(fmt::format("cannot write {}: {}", path, oiioMessage(out->geterror(), temp, path)));
    out.reset();
    moveIntoPlace();
}

ImageRGBA readImage(const std::string& path) {
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);  // alpha back as it was stored
    auto in = OIIO::ImageInput::open(path, &config);
    if (!in) throw ImageIoError(fmt::format("cannot read {}: {}", path, oiioMessage(OIIO::geterror())));

    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.depth > 1) {
        throw ImageIoError(fmt::format("cannot read {}: unsupported image of {}x{}x{} with {} channels", path,
                                       spec.width, spec.height, spec.depth, spec.nchannels));
    }
    const int width = spec.width;
    const int height = spec.height;
    const int channels = std::min(spec.nchannels, 4);
    const std::size_t count = std::size_t(width) * std::size_t(height);
    std::vector<float> data(count * channels);
    if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, data.data())) {
        throw ImageIoError(fmt::format("cannot read {}: {}", path, oiioMessage(in->geterror())));
    }

    const std::string colorSpace = spec.get_string_attribute("oiio:ColorSpace");
    const bool integer = spec.format.basetype != OIIO::TypeDesc::FLOAT &&
                         spec.format.basetype != OIIO::TypeDesc::HALF &&
                         spec.format.basetype != OIIO::TypeDesc::DOUBLE;
    const bool declaredLinear = colorSpace == "Linear" || colorSpace == "linear" || colorSpace == "scene_linear";
    const bool srgb = colorSpace == "sRGB" || (integer && !declaredLinear);
    // Which of the first `channels` channels is alpha: the declared one, or the last of 2 or 4.
    int alpha = spec.alpha_channel;
    if (alpha < 0 || alpha >= channels) alpha = (channels == 2 || channels == 4) ? channels - 1 : -1;

    ImageRGBA image(width, height);
    for (std::size_t i = 0; i < count; ++i) {
        const float* src = &data[i * channels];
        float* dst = &image.pixels[i * 4];
        float colour[3];
        int colourChannels = 0;
        for (int c = 0; c < channels && colourChannels < 3; ++c) {
            if (c == alpha) continue;
            colour[colourChannels++] = srgb ? srgbDecode(src[c]) : src[c];
        }
        if (colourChannels == 1) colour[1] = colour[2] = colour[0];  // gray
        else if (colourChannels == 2) colour[2] = 0.0f;              // two colour channels: blue empty
        else if (colourChannels == 0) colour[0] = colour[1] = colour[2] = 0.0f;
        dst[0] = colour[0];
        dst[1] = colour[1];
        dst[2] = colour[2];
        dst[3] = alpha >= 0 ? src[alpha] : 1.0f;
    }
    return image;
}

ImageRGBA resizeImage(const ImageRGBA& image, int width, int height) {
    if (image.width <= 0 || image.height <= 0 || width <= 0 || height <= 0) return {};
    const OIIO::ImageSpec from(image.width, image.height, 4, OIIO::TypeDesc::FLOAT);
    const OIIO::ImageBuf source(from, const_cast<float*>(image.pixels.data()));  // read only
    OIIO::ImageBuf target(OIIO::ImageSpec(width, height, 4, OIIO::TypeDesc::FLOAT));
    // The box spans one target pixel or, enlarging, one source pixel (in target pixels).
    const float box = std::max({1.0f, float(width) / float(image.width), float(height) / float(image.height)});
    if (!OIIO::ImageBufAlgo::resize(target, source, "box", box))
        throw ImageIoError(fmt::format("cannot resize a {}x{} image to {}x{}: {}", image.width, image.height, width,
                                       height, target.geterror()));
    ImageRGBA result(width, height);
    target.get_pixels(OIIO::ROI(0, width, 0, height, 0, 1, 0, 4), OIIO::TypeDesc::FLOAT, result.pixels.data());
    return result;
}

}  // namespace caustica
