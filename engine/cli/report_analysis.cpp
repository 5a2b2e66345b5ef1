#include "report_analysis.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

namespace caustica::cli::report {

std::string csvField(const std::string& value) {
    if (value.find_first_of(",\"\n\r") == std::string::npos) return value;
    std::string quoted = "\"";
    for (char c : value) {
        if (c == '"') quoted += '"';
        quoted += c;
    }
    return quoted + "\"";
}

namespace {
std::string number(double v) {
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    return fmt::format("{:.6g}", v);
}
}  // namespace

std::string csvLine(const Row& r) {
    std::vector<std::string> f;
    f.push_back(csvField(r.scene));
    f.push_back(r.method);
    f.push_back(std::to_string(r.width));
    f.push_back(std::to_string(r.height));
    f.push_back(r.method != "reference" ? std::to_string(r.slices) : "");
    f.push_back(r.method == "reference" ? std::to_string(r.spp) : "");
    f.push_back(csvField(r.device));
    f.push_back(r.gpuMs >= 0.0 ? fmt::format("{:.3f}", r.gpuMs) : "");
    f.push_back(fmt::format("{:.3f}", r.wallMs));
    for (double v : {r.rmse, r.psnr, r.meanRelError, r.ssim}) f.push_back(r.measured ? number(v) : "");
    f.push_back(r.method == "auto" ? number(r.targetError) : "");
    f.push_back(r.method == "auto" ? number(r.lightScale) : "");
    std::string line;
    for (std::size_t i = 0; i < f.size(); ++i) line += (i ? "," : "") + f[i];
    return line;
}

void writeCsv(const std::string& path, const std::vector<Row>& rows) {
    const std::string temporary = path + ".tmp";
    {
        std::ofstream out(temporary);
        if (!out) throw std::runtime_error("cannot write " + temporary);
        out << kCsvHeader << "\n";
        for (const Row& r : rows) out << csvLine(r) << "\n";
        if (!out) throw std::runtime_error("cannot write " + temporary);
    }
    std::filesystem::rename(temporary, path);
}

TimeToError timeToReach(std::vector<Point> curve, double error) {
    curve.erase(std::remove_if(curve.begin(), curve.end(),
                               [](const Point& p) {
                                   return !(p.seconds > 0.0) || !(p.error > 0.0) || !std::isfinite(p.error);
                               }),
                curve.end());
    std::sort(curve.begin(), curve.end(), [](const Point& a, const Point& b) { return a.seconds < b.seconds; });
    TimeToError result;
    if (curve.empty() || !(error > 0.0) || !std::isfinite(error)) return result;
    if (curve.front().error <= error) {
        result.seconds = curve.front().seconds;
        result.kind = TimeToError::Kind::AtOrBeforeFirst;
        return result;
    }
    for (std::size_t i = 0; i + 1 < curve.size(); ++i) {
        const Point& a = curve[i];
        const Point& b = curve[i + 1];
        if (a.error >= error && b.error <= error) {
            const double la = std::log(a.error), lb = std::log(b.error);
            const double u = la == lb ? 0.0 : (std::log(error) - la) / (lb - la);
            result.seconds = std::exp(std::log(a.seconds) + u * (std::log(b.seconds) - std::log(a.seconds)));
            result.kind = TimeToError::Kind::Interpolated;
            return result;
        }
    }
    // Below every point: extend the curve from its last point with the slope of a least-squares fit
    // of all points, or with the Monte Carlo rate (error ~ time^-1/2) when the fit does not fall.
    std::vector<double> t, e;
    for (const Point& p : curve) t.push_back(p.seconds), e.push_back(p.error);
    double slope = curve.size() >= 2 ? logLogSlope(t, e) : 0.0;
    if (!(slope < -0.1)) slope = -0.5;
    const Point& last = curve.back();
    result.seconds = last.seconds * std::exp((std::log(error) - std::log(last.error)) / slope);
    result.kind = TimeToError::Kind::Extrapolated;
    return result;
}

std::optional<BestPoint> bestPoint(const std::vector<Point>& points, double tolerance) {
    std::optional<BestPoint> result;
    for (std::size_t i = 0; i < points.size(); ++i) {
        if (!std::isfinite(points[i].error)) continue;
        if (!result || points[i].error < points[result->best].error) result = BestPoint{i, i};
    }
    if (!result) return result;
    const double limit = (1.0 + tolerance) * points[result->best].error;
    double fastest = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < points.size(); ++i)
        if (std::isfinite(points[i].error) && points[i].error <= limit && points[i].seconds < fastest) {
            fastest = points[i].seconds;
            result->fastest = i;
        }
    return result;
}

double logLogSlope(const std::vector<double>& x, const std::vector<double>& error) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int n = 0;
    for (std::size_t i = 0; i < x.size() && i < error.size(); ++i) {
        if (!(x[i] > 0.0) || !(error[i] > 0.0) || !std::isfinite(error[i])) continue;
        const double lx = std::log(x[i]), ly = std::log(error[i]);
        sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
        ++n;
    }
    const double d = n * sxx - sx * sx;
    if (n < 2 || d == 0.0) return std::numeric_limits<double>::quiet_NaN();
    return (n * sxy - sx * sy) / d;
}

}  // namespace caustica::cli::report
