#pragma once
// Figures of merit of one run, as the paper compares its controllers (sec. V).

#include <string>
#include <vector>

#include "balancer/lab/closed_loop.hpp"

namespace balancer {

struct RunMetrics {
  std::string controller;
  bool fell = false;
  double steady_from_s = 0.0;  ///< metrics use samples with t >= this
  double tilt_p2p_rad = 0.0;   ///< max - min of the true tilt over the steady part
  double tilt_rms_rad = 0.0;
  double rate_rms_rad_s = 0.0;
  double resonance_hz = 0.0;            ///< highest FFT peak of the tilt rate above 10 Hz
  double resonance_amplitude_db = 0.0;  ///< dB re 1 rad/s
  double band_30_40hz_db = 0.0;         ///< highest tilt-rate peak between 30 and 40 Hz
  double backlash_mode_fraction = 0.0;  ///< share of cycles the estimator said "backlash"
  double gap_open_fraction = 0.0;       ///< share of cycles the model's gear was really open
  double control_rms_v = 0.0;           ///< applied armature voltage
  double wheel_p2p_rad = 0.0;  ///< max - min of the true wheel angle: how far the robot wandered
  double gear_contacts_per_s = 0.0;  ///< the teeth meeting (TraceSample::gear_contacts)
  /// Median and max over the periods with contacts of each one's fastest contact, motor side.
  double contact_speed_median_rad_s = 0.0;
  double contact_speed_max_rad_s = 0.0;
  double sim_speed_x_realtime = 0.0;
};

/// With less than 1 s of steady samples (an early fall) only `fell` is meaningful and
/// tilt_p2p_rad is infinite (null in JSON).
[[nodiscard]] RunMetrics summarize(const std::string& controller, const RunResult& r,
                                   double steady_from_s, double sample_rate_hz);

/// Every controller of kAllControllers on the same plant, pushes and seed, summarised over the
/// configuration's steady part. Set-up code (allocates the traces).
struct Comparison {
  std::vector<std::string> names;
  std::vector<RunResult> runs;
  std::vector<RunMetrics> metrics;
};
[[nodiscard]] Comparison compare_controllers(const SimulationSetup& c, const RunOptions& o);

}  // namespace balancer
