// Image files: EXR and PNG round trips, the sRGB encoding, atomic replacement of the target.
#include <caustica/image.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

namespace fs = std::filesystem;
using caustica::ImageIoError;
using caustica::ImageRGBA;
using caustica::readImage;
using caustica::writeImage;

namespace {

// A fresh directory per test, removed afterwards.
class ImageIoTest : public ::testing::Test {
protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        // A parametrized test's name holds a '/'.
        std::string name = info->name();
        std::replace(name.begin(), name.end(), '/', '_');
        dir = fs::temp_directory_path() / ("caustica_image_io_" + name + "_" + std::to_string(::getpid()));
        fs::remove_all(dir);
        fs::create_directories(dir);
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(dir, ec);
    }
    // Names in `where` that look like temporary files of writeImage.
    static std::vector<std::string> tempFiles(const fs::path& where) {
        std::vector<std::string> found;
        if (!fs::is_directory(where)) return found;
        for (const auto& entry : fs::directory_iterator(where)) {
            const std::string name = entry.path().filename().string();
            if (name.find(".tmp-") != std::string::npos) found.push_back(name);
        }
        return found;
    }
    fs::path dir;
};

ImageRGBA gradient(int w, int h) {
    ImageRGBA image(w, h);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            float* p = image.at(x, y);
            p[0] = float(x) / float(w - 1);
            p[1] = float(y) / float(h - 1);
            p[2] = 0.5f * float(x + y) / float(w + h - 2);
            p[3] = 1.0f - 0.5f * float(x) / float(w - 1);
        }
    }
    return image;
}

float srgbDecode(float e) { return e <= 0.04045f ? e / 12.92f : std::pow((e + 0.055f) / 1.055f, 2.4f); }

}  // namespace

TEST_F(ImageIoTest, ExrRoundTripIsExact) {
    ImageRGBA image(7, 5);
    for (std::size_t i = 0; i < image.pixels.size(); ++i) {
        image.pixels[i] = float(i) * 0.1234567f - 3.0f;  // negative and above 1, not representable in half
    }
    image.at(2, 3)[0] = 12345.678f;
    image.at(4, 1)[2] = 1.0e-7f;
    const std::string path = (dir / "exact.exr").string();
    writeImage(path, image);
    ImageRGBA back = readImage(path);
    ASSERT_EQ(back.width, 7);
    ASSERT_EQ(back.height, 5);
    ASSERT_EQ(back.pixels.size(), image.pixels.size());
    for (std::size_t i = 0; i < image.pixels.size(); ++i) EXPECT_EQ(back.pixels[i], image.pixels[i]) << "float " << i;
}

TEST_F(ImageIoTest, ExrKeepsNonFiniteValues) {
    ImageRGBA image(2, 1);
    image.at(0, 0)[0] = std::numeric_limits<float>::quiet_NaN();
    image.at(1, 0)[1] = std::numeric_limits<float>::infinity();
    const std::string path = (dir / "nan.exr").string();
    writeImage(path, image);
    ImageRGBA back = readImage(path);
    EXPECT_TRUE(std::isnan(back.at(0, 0)[0]));
    EXPECT_TRUE(std::isinf(back.at(1, 0)[1]));
}

TEST_F(ImageIoTest, PngRoundTripWithinQuantisation) {
    ImageRGBA image = gradient(33, 17);
    const std::string path = (dir / "gradient.png").string();
    writeImage(path, image);
    ImageRGBA back = readImage(path);
    ASSERT_EQ(back.width, 33);
    ASSERT_EQ(back.height, 17);
    auto encode = [](float l) { return l <= 0.0031308f ? 12.92f * l : 1.055f * std::pow(l, 1.0f / 2.4f) - 0.055f; };
    for (int y = 0; y < 17; ++y) {
        for (int x = 0; x < 33; ++x) {
            for (int c = 0; c < 3; ++c) {
                // In the encoded domain the error is at most half a step.
                EXPECT_NEAR(encode(back.at(x, y)[c]), encode(image.at(x, y)[c]), 0.5f / 255.0f + 1e-5f)
                    << x << "," << y << " channel " << c;
                // Linearly, half a step times the steepest slope of the decoding curve (2.4 / 1.055
                // at 1): a little over 1/255 near white, far less in the shadows.
                EXPECT_NEAR(back.at(x, y)[c], image.at(x, y)[c], 0.5f / 255.0f * 2.28f)
                    << x << "," << y << " channel " << c;
            }
            EXPECT_NEAR(back.at(x, y)[3], image.at(x, y)[3], 0.5f / 255.0f + 1e-6f) << "alpha " << x << "," << y;
        }
    }
}

TEST_F(ImageIoTest, PngStoresSrgbBytes) {
    // Linear 0.5 encodes to 0.7354, byte 188; 0.0031308 and below are linear (x 12.92).
    ImageRGBA image(5, 1);
    const float values[5] = {0.5f, 0.002f, 1.0f, 0.0f, 0.5f};
    for (int x = 0; x < 5; ++x) {
        float* p = image.at(x, 0);
        p[0] = p[1] = p[2] = values[x];
        p[3] = 1.0f;
    }
    image.at(3, 0)[3] = 0.5f;  // alpha is stored linearly: 128
    image.at(4, 0)[3] = 0.25f;  // and colour is not premultiplied by it
    const std::string path = (dir / "known.png").string();
    writeImage(path, image);
    ImageRGBA back = readImage(path);
    // Re-encode what was read to recover the bytes exactly.
    auto byteOf = [](float linear) {
        float e = linear <= 0.0031308f ? 12.92f * linear : 1.055f * std::pow(linear, 1.0f / 2.4f) - 0.055f;
        return int(std::lround(e * 255.0f));
    };
    EXPECT_EQ(byteOf(back.at(0, 0)[0]), 188);
    EXPECT_NEAR(back.at(0, 0)[0], srgbDecode(188.0f / 255.0f), 1e-6f);
    EXPECT_EQ(byteOf(back.at(1, 0)[1]), 7);  // 0.002 * 12.92 * 255 = 6.59
    EXPECT_EQ(byteOf(back.at(2, 0)[2]), 255);
    EXPECT_EQ(byteOf(back.at(3, 0)[0]), 0);
    EXPECT_EQ(int(std::lround(back.at(3, 0)[3] * 255.0f)), 128);
    EXPECT_FLOAT_EQ(back.at(0, 0)[3], 1.0f);
    EXPECT_EQ(byteOf(back.at(4, 0)[0]), 188);
    EXPECT_EQ(int(std::lround(back.at(4, 0)[3] * 255.0f)), 64);
}

TEST_F(ImageIoTest, PngClampsAndZeroesNaN) {
    ImageRGBA image(1, 1);
    float* p = image.at(0, 0);
    p[0] = 7.0f;
    p[1] = -2.0f;
    p[2] = std::numeric_limits<float>::quiet_NaN();
    p[3] = 1.0f;
    const std::string path = (dir / "clamp.png").string();
    writeImage(path, image);
    ImageRGBA back = readImage(path);
    EXPECT_FLOAT_EQ(back.at(0, 0)[0], 1.0f);
    EXPECT_FLOAT_EQ(back.at(0, 0)[1], 0.0f);
    EXPECT_FLOAT_EQ(back.at(0, 0)[2], 0.0f);
}

namespace {
class ImageFormat : public ImageIoTest, public ::testing::WithParamInterface<const char*> {};
}  // namespace

TEST_P(ImageFormat, TiffAndJpegAreReadBackLinear) {
    ImageRGBA image(8, 8);
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) {
            float* p = image.at(x, y);
            p[0] = p[1] = p[2] = 0.5f;
            p[3] = 1.0f;
        }
    const char* name = GetParam();
    const std::string path = (dir / name).string();
    writeImage(path, image);
    ImageRGBA back = readImage(path);
    ASSERT_EQ(back.width, 8) << name;
    EXPECT_NEAR(back.at(3, 3)[0], 0.5f, 2.0f / 255.0f) << name;
    EXPECT_FLOAT_EQ(back.at(3, 3)[3], 1.0f) << name;
}

INSTANTIATE_TEST_SUITE_P(ImageIoTest, ImageFormat, ::testing::Values("flat.tif", "flat.jpg"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                             return std::string(info.param) == "flat.tif" ? "Tiff" : "Jpeg";
                         });

TEST_F(ImageIoTest, CreatesMissingParentDirectories) {
    const fs::path path = dir / "a" / "b" / "c" / "image.exr";
    writeImage(path.string(), gradient(4, 4));
    EXPECT_TRUE(fs::is_regular_file(path));
    EXPECT_TRUE(tempFiles(path.parent_path()).empty());
}

TEST_F(ImageIoTest, WriteUnderAFileThrowsAndLeavesNothing) {
    // The parent "directory" is a regular file, so no directory can be made there.
    const fs::path blocker = dir / "blocker";
    std::ofstream(blocker) << "not a directory";
    const fs::path path = blocker / "sub" / "image.png";
    try {
        writeImage(path.string(), gradient(4, 4));
        FAIL() << "writeImage did not throw";
    } catch (const ImageIoError& e) {
        EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    }
    EXPECT_TRUE(tempFiles(dir).empty());
    EXPECT_FALSE(fs::exists(path));
}

TEST_F(ImageIoTest, FailedRenameRemovesTheTemporaryFile) {
    // The target name is taken by a non-empty directory: the temporary file can be written, but
    // not renamed onto it.
    const fs::path path = dir / "taken.exr";
    fs::create_directories(path / "inside");
    EXPECT_THROW(writeImage(path.string(), gradient(4, 4)), ImageIoError);
    EXPECT_TRUE(tempFiles(dir).empty()) << tempFiles(dir).front();
    EXPECT_TRUE(fs::is_directory(path / "inside"));
}

TEST_F(ImageIoTest, UnknownFormatThrowsAndLeavesNothing) {
    const fs::path path = dir / "image.nosuchformat";
    EXPECT_THROW(writeImage(path.string(), gradient(4, 4)), ImageIoError);
    EXPECT_THROW(writeImage((dir / "noextension").string(), gradient(4, 4)), ImageIoError);
    EXPECT_TRUE(tempFiles(dir).empty());
    EXPECT_FALSE(fs::exists(path));
}

TEST_F(ImageIoTest, OverwriteReplacesTheWholeFile) {
    const fs::path path = dir / "over.exr";
    ImageRGBA big(64, 64);
    for (float& v : big.pixels) v = 0.25f;
    writeImage(path.string(), big);
    const auto bigSize = fs::file_size(path);

    ImageRGBA small(2, 3);
    for (float& v : small.pixels) v = 0.75f;
    writeImage(path.string(), small);
    EXPECT_LT(fs::file_size(path), bigSize);
    ImageRGBA back = readImage(path.string());
    ASSERT_EQ(back.width, 2);
    ASSERT_EQ(back.height, 3);
    for (float v : back.pixels) EXPECT_EQ(v, 0.75f);
    EXPECT_TRUE(tempFiles(dir).empty());

    // An earlier non-image file under the name is replaced too.
    const fs::path png = dir / "was_text.png";
    std::ofstream(png) << std::string(100000, 'x');
    writeImage(png.string(), small);
    EXPECT_LT(fs::file_size(png), 100000u);
    EXPECT_EQ(readImage(png.string()).width, 2);
}

TEST_F(ImageIoTest, ReadMissingOrCorruptThrows) {
    EXPECT_THROW(readImage((dir / "missing.exr").string()), ImageIoError);
    const fs::path junk = dir / "junk.png";
    std::ofstream(junk) << "this is not a png";
    try {
        readImage(junk.string());
        FAIL() << "readImage did not throw";
    } catch (const ImageIoError& e) {
        EXPECT_NE(std::string(e.what()).find("junk.png"), std::string::npos) << e.what();
    }
}

TEST_F(ImageIoTest, InvalidImageIsNotWritten) {
    ImageRGBA broken(4, 4);
    broken.pixels.resize(10);
    EXPECT_THROW(writeImage((dir / "broken.exr").string(), broken), ImageIoError);
    EXPECT_THROW(writeImage((dir / "empty.exr").string(), ImageRGBA()), ImageIoError);
    EXPECT_FALSE(fs::exists(dir / "broken.exr"));
}

namespace {

void writeBytes(const fs::path& path, const std::string& header, const void* data, std::size_t size) {
    std::ofstream out(path, std::ios::binary);
    out << header;
    out.write(static_cast<const char*>(data), std::streamsize(size));
}

}  // namespace

TEST_F(ImageIoTest, OneChannelFloatReadsAsGrayWithOpaqueAlpha) {
    // Portable float map, one channel, little-endian (negative scale), bottom row first.
    const float rows[2][3] = {{0.0f, 0.25f, 2.0f}, {0.5f, 0.75f, 1.0f}};  // bottom row, then top row
    const fs::path path = dir / "gray.pfm";
    writeBytes(path, "Pf\n3 2\n-1.0\n", rows, sizeof rows);
    ImageRGBA image = readImage(path.string());
    ASSERT_EQ(image.width, 3);
    ASSERT_EQ(image.height, 2);
    EXPECT_FLOAT_EQ(image.at(0, 0)[0], 0.5f);  // top row is the second one stored
    EXPECT_FLOAT_EQ(image.at(2, 1)[0], 2.0f);  // float files are linear: no decoding, no clamp
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 3; ++x) {
            const float* p = image.at(x, y);
            EXPECT_EQ(p[1], p[0]);
            EXPECT_EQ(p[2], p[0]);
            EXPECT_EQ(p[3], 1.0f);
        }
}

TEST_F(ImageIoTest, ThreeChannelFloatGetsOpaqueAlpha) {
    const float pixel[3] = {0.1f, 0.2f, 3.0f};
    const fs::path path = dir / "rgb.pfm";
    writeBytes(path, "PF\n1 1\n-1.0\n", pixel, sizeof pixel);
    ImageRGBA image = readImage(path.string());
    ASSERT_EQ(image.width, 1);
    EXPECT_FLOAT_EQ(image.at(0, 0)[0], 0.1f);
    EXPECT_FLOAT_EQ(image.at(0, 0)[1], 0.2f);
    EXPECT_FLOAT_EQ(image.at(0, 0)[2], 3.0f);
    EXPECT_FLOAT_EQ(image.at(0, 0)[3], 1.0f);
}

TEST_F(ImageIoTest, EightBitGrayIsLinearised) {
    const std::uint8_t bytes[2] = {188, 255};
    const fs::path path = dir / "gray.pgm";
    writeBytes(path, "P5\n2 1\n255\n", bytes, sizeof bytes);
    ImageRGBA image = readImage(path.string());
    ASSERT_EQ(image.width, 2);
    EXPECT_NEAR(image.at(0, 0)[0], srgbDecode(188.0f / 255.0f), 1e-6f);
    EXPECT_NEAR(image.at(0, 0)[2], srgbDecode(188.0f / 255.0f), 1e-6f);
    EXPECT_FLOAT_EQ(image.at(1, 0)[1], 1.0f);
    EXPECT_FLOAT_EQ(image.at(1, 0)[3], 1.0f);
}

namespace caustica {
void PrintTo(const ImageFormat& format, std::ostream* out) { *out << format.extension; }
}  // namespace caustica

namespace {
class WritableFormat : public ImageIoTest, public ::testing::WithParamInterface<caustica::ImageFormat> {};
}  // namespace

// Every extension writeImage lists is written and read back: the size, the colour (linear within
// float rounding, 8-bit within quantisation, JPEG within its loss on a smooth image) and alpha
// where the format has it.
TEST_P(WritableFormat, IsWrittenAndReadBack) {
    const caustica::ImageFormat format = GetParam();
    constexpr int kWidth = 64, kHeight = 32;
    const ImageRGBA image = gradient(kWidth, kHeight);
    const fs::path path = dir / (std::string("image") + format.extension);
    writeImage(path.string(), image);
    EXPECT_TRUE(tempFiles(dir).empty());
    const ImageRGBA back = readImage(path.string());
    ASSERT_EQ(back.width, kWidth);
    ASSERT_EQ(back.height, kHeight);
    const bool jpeg = std::string(format.extension).find("jp") != std::string::npos;
    const float tolerance = format.linear ? 1e-2f : jpeg ? 0.15f : 0.5f / 255.0f * 2.28f;
    int wrong = 0;
    double mean[3] = {0.0, 0.0, 0.0};  // of the differences
    for (int y = 0; y < kHeight; ++y)
        for (int x = 0; x < kWidth; ++x) {
            for (int c = 0; c < 3; ++c) mean[c] += double(back.at(x, y)[c] - image.at(x, y)[c]) / (kWidth * kHeight);
            for (int c = 0; c < 3; ++c)
                if (std::abs(back.at(x, y)[c] - image.at(x, y)[c]) > tolerance && wrong++ < 5)
                    ADD_FAILURE() << x << "," << y << " channel " << c << ": " << back.at(x, y)[c] << " for "
                                  << image.at(x, y)[c];
            const float alpha = format.channels == 4 ? image.at(x, y)[3] : 1.0f;
            if (std::abs(back.at(x, y)[3] - alpha) > 1.0f / 255.0f && wrong++ < 5)
                ADD_FAILURE() << x << "," << y << " alpha " << back.at(x, y)[3] << " for " << alpha;
        }
    EXPECT_EQ(wrong, 0);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(mean[c], 0.0, jpeg ? 0.01 : tolerance) << "channel " << c;
}

INSTANTIATE_TEST_SUITE_P(ImageIoTest, WritableFormat, ::testing::ValuesIn(caustica::writableImageFormats()),
                         [](const ::testing::TestParamInfo<caustica::ImageFormat>& info) {
                             return std::string(info.param.extension + 1);
                         });

// PFM keeps linear floats beyond [0, 1] exactly, top row first as every image here is.
TEST_F(ImageIoTest, PfmKeepsLinearFloats) {
    ImageRGBA image(3, 2);
    for (std::size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = float(i) * 0.37f - 1.0f;
    image.at(2, 1)[1] = 12345.678f;
    const std::string path = (dir / "linear.pfm").string();
    writeImage(path, image);
    const ImageRGBA back = readImage(path);
    ASSERT_EQ(back.width, 3);
    ASSERT_EQ(back.height, 2);
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 3; ++x)
            for (int c = 0; c < 3; ++c) EXPECT_EQ(back.at(x, y)[c], image.at(x, y)[c]) << x << "," << y << "," << c;
}

// A write that fails says which file the caller asked for, never the temporary file.
TEST_F(ImageIoTest, FailedWriteNamesTheTargetNotTheTemporaryFile) {
    for (const caustica::ImageFormat& format : caustica::writableImageFormats()) {
        const std::string path = std::string("/proc/caustica-image-io-test") + format.extension;
        try {
            writeImage(path, gradient(4, 4));
            ADD_FAILURE() << path << " was written";
        } catch (const ImageIoError& e) {
            const std::string message = e.what();
            EXPECT_EQ(message.rfind("cannot write " + path + ": ", 0), 0u) << message;
            EXPECT_EQ(message.find(".tmp-"), std::string::npos) << message;
        }
    }
}

TEST_F(ImageIoTest, UnknownExtensionSaysWhichWork) {
    const std::string path = (dir / "image.Webp2").string();
    try {
        writeImage(path, gradient(4, 4));
        FAIL() << "writeImage did not throw";
    } catch (const ImageIoError& e) {
        const std::string message = e.what();
        EXPECT_EQ(message, "cannot write " + path + ": unknown image format '.Webp2', not one of " +
                               caustica::describeWritableImageFormats());
        for (const caustica::ImageFormat& format : caustica::writableImageFormats())
            EXPECT_NE(message.find(format.extension), std::string::npos) << format.extension;
    }
    EXPECT_THROW(caustica::checkImageExtension(path), ImageIoError);
    EXPECT_NO_THROW(caustica::checkImageExtension((dir / "image.PNG").string()));
    EXPECT_TRUE(tempFiles(dir).empty());
}

// Resizing averages the area each target pixel covers: a 4x2 image of two 2x2 blocks to 2x1.
TEST(ImageResize, EachPixelIsTheMeanOfTheAreaItCovers) {
    caustica::ImageRGBA image(4, 2);
    const float values[2][4] = {{1.0f, 3.0f, 10.0f, 20.0f}, {5.0f, 7.0f, 30.0f, 40.0f}};
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 4; ++x)
            for (int c = 0; c < 4; ++c) image.at(x, y)[c] = values[y][x] * float(c + 1);
    const caustica::ImageRGBA small = caustica::resizeImage(image, 2, 1);
    ASSERT_EQ(small.width, 2);
    ASSERT_EQ(small.height, 1);
    for (int c = 0; c < 4; ++c) {
        EXPECT_NEAR(small.at(0, 0)[c], 4.0f * float(c + 1), 1e-4f) << c;   // (1 + 3 + 5 + 7) / 4
        EXPECT_NEAR(small.at(1, 0)[c], 25.0f * float(c + 1), 1e-4f) << c;  // (10 + 20 + 30 + 40) / 4
    }
    EXPECT_EQ(caustica::resizeImage(image, 0, 1).width, 0);
}

// Enlarging (a thumbnail of a tiny render) keeps the values: a constant image stays constant.
TEST(ImageResize, EnlargingKeepsAConstantImage) {
    caustica::ImageRGBA image(3, 2);
    for (float& v : image.pixels) v = 0.75f;
    const caustica::ImageRGBA large = caustica::resizeImage(image, 256, 171);
    ASSERT_EQ(large.width, 256);
    ASSERT_EQ(large.height, 171);
    for (float v : large.pixels) ASSERT_NEAR(v, 0.75f, 1e-4f);
}
