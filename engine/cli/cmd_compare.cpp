// `caustica compare A B [--mask M] [--epsilon E] [--json]`: error metrics of image A against the
// reference image B (see caustica/metrics.hpp). Prints one `name value` line per metric, or a JSON
// object with --json (non-finite numbers, such as the PSNR of identical images, as null since JSON
// has no infinities). Exits 0 whenever the images could be compared, however different they are;
// 2 when a file is missing or unreadable or the sizes differ.
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include <caustica/image.hpp>
#include <caustica/metrics.hpp>

#include "command.hpp"

namespace caustica::cli {

namespace {

struct CompareOptions {
    std::string test;
    std::string reference;
    std::string mask;
    double epsilon = 1e-2;
    bool json = false;
};

std::string jsonNumber(double value) { return std::isfinite(value) ? fmt::format("{}", value) : "null"; }

int runCompare(const CompareOptions& options) {
    ImageMetrics m;
    try {
        ImageRGBA test = readImage(options.test);
        ImageRGBA reference = readImage(options.reference);
        ImageRGBA mask;
        if (!options.mask.empty()) mask = readImage(options.mask);
        m = compareImages(test, reference, options.mask.empty() ? nullptr : &mask, options.epsilon);
        if (!options.mask.empty() && m.pixels == 0)
            throw std::invalid_argument(fmt::format("the mask {} covers no pixel (none has a luminance above 0.5): "
                                                    "there is nothing to compare",
                                                    options.mask));
    } catch (const ImageIoError& e) {
        fmt::print(stderr, "caustica compare: error: {}\n", e.what());
        return kExitInvalid;
    } catch (const std::invalid_argument& e) {
        fmt::print(stderr, "caustica compare: error: {}\n", e.what());
        return kExitInvalid;
    }
    if (options.json) {
        fmt::print("{{\"rmse\": {}, \"psnr\": {}, \"mean_rel_error\": {}, \"ssim\": {}, \"pixels\": {}, "
                   "\"non_finite\": {}}}\n",
                   jsonNumber(m.rmse), jsonNumber(m.psnr), jsonNumber(m.meanRelError), jsonNumber(m.ssim), m.pixels,
                   m.nonFinite);
    } else {
        fmt::print("rmse {}\npsnr {}\nmean_rel_error {}\nssim {}\npixels {}\nnon_finite {}\n", m.rmse, m.psnr,
                   m.meanRelError, m.ssim, m.pixels, m.nonFinite);
    }
    std::fflush(stdout);
    return kExitOk;
}

const RegisterCommand registerCompare(60, [](CLI::App& app) -> std::function<int()> {
    auto options = std::make_shared<CompareOptions>();
    CLI::App* sub = app.add_subcommand("compare", "Error metrics (RMSE, PSNR, mean relative error, SSIM) of an "
                                                  "image against a reference");
    sub->add_option("test", options->test, "Image to judge")->required();
    sub->add_option("reference", options->reference, "Reference image")->required();
    sub->add_option("--mask", options->mask, "Only pixels whose mask luminance is above 0.5 count");
    sub->add_option("--epsilon", options->epsilon, "Added to |reference| in the relative error")
        ->check(nonNegativeNumber())
        ->capture_default_str();
    sub->add_flag("--json", options->json, "Print a JSON object");
    return [sub, options]() { return sub->parsed() ? runCompare(*options) : -1; };
});

}  // namespace

}  // namespace caustica::cli
