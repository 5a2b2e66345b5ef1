// The numbers of `caustica report`: its rows, the CSV they are written to, and the analysis of the
// error curves (the sweep's best error and when it is reached, the reference's time to reach an
// error, interpolated in log-log).
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <vector>

namespace caustica::cli::report {

struct Row {
    std::string scene;
    std::string method;  // "sweep", "reference" or "auto" (the sweep with quality auto, its calibration timed too)
    int width = 0, height = 0;
    int slices = 0;  // sweep and auto (the slices chosen)
    double lightScale = 0.0, targetError = 0.0;  // auto only: the light grid chosen, for the target error
    int spp = 0;     // reference only
    std::string device;
    double gpuMs = -1.0;  // < 0: not measured (the reference, or no timestamps)
    double wallMs = 0.0;
    // Against the converged reference of the same size, over the pixels its coverage counts.
    // Absent for the converged reference itself (it is the yardstick).
    bool measured = false;
    double rmse = 0.0, psnr = 0.0, meanRelError = 0.0, ssim = 0.0;
};

inline constexpr const char* kCsvHeader =
    "scene,method,width,height,slices,spp,device,gpu_ms,wall_ms,rmse,psnr,mean_rel_error,ssim,target_error,light_scale";

// A CSV field, quoted when it holds a comma, a quote or a line break.
std::string csvField(const std::string& value);
std::string csvLine(const Row& row);
void writeCsv(const std::string& path, const std::vector<Row>& rows);

struct Point {
    double seconds = 0.0;
    double error = 0.0;
};

// Time the curve (points of increasing time) needs to reach `error`, interpolating log(time)
// linearly in log(error) between the first two consecutive points that bracket it.
struct TimeToError {
    double seconds = 0.0;
    enum class Kind { Interpolated, AtOrBeforeFirst, Extrapolated, Unknown } kind = Kind::Unknown;
};
TimeToError timeToReach(std::vector<Point> curve, double error);

// The sweep's best error on one curve and the fastest setting that comes within `tolerance` of it.
struct BestPoint {
    std::size_t best = 0;     // index of the smallest error
    std::size_t fastest = 0;  // index of the fastest point with error <= (1 + tolerance) * best
};
std::optional<BestPoint> bestPoint(const std::vector<Point>& points, double tolerance = 0.05);

// Least-squares slope of log(error) against log(x).
double logLogSlope(const std::vector<double>& x, const std::vector<double>& error);

}  // namespace caustica::cli::report
