#pragma once
// The lab's outputs: JSON objects, CSV time series and gnuplot figures.

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "balancer/control/lqr.hpp"
#include "balancer/lab/closed_loop.hpp"
#include "balancer/lab/metrics.hpp"

namespace balancer {

/// Runs gnuplot on a script; throws naming the script (and the package) when it fails.
void run_gnuplot(const std::filesystem::path& script);

[[nodiscard]] nlohmann::json to_json(const LqrDesign& d);
[[nodiscard]] nlohmann::json to_json(const RunMetrics& m);

/// A fixed-width table, one row per run.
[[nodiscard]] std::string metrics_table(const std::vector<RunMetrics>& runs);

/// One CSV per run (header + one row per control period). Throws on I/O errors.
void write_trace_csv(const std::filesystem::path& file, const RunResult& r);

/// PNG figures like the paper's Fig. 9-19 (tilt and rate over time, their FFT), one per run and
/// one overlay, drawn by gnuplot (pngcairo). Throws std::runtime_error if gnuplot fails.
void plot_runs(const std::filesystem::path& dir, const std::vector<std::string>& names,
               const std::vector<RunResult>& runs, double steady_from_s, double sample_rate_hz);

/// One PNG with the runs drawn over each other: tilt and applied voltage over the run, the
/// voltage over 0.3 s from zoom_from_s, and the tilt rate's FFT over the steady part. Its data
/// and gnuplot script go to data/ beside it. Throws std::runtime_error if gnuplot fails.
void plot_beside(const std::filesystem::path& png, const std::string& title,
                 const std::vector<std::string>& names, const std::vector<RunResult>& runs,
                 double steady_from_s, double sample_rate_hz, double zoom_from_s);

}  // namespace balancer
