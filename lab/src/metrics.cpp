#include "balancer/lab/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "balancer/control/controllers.hpp"
#include "balancer/signal/spectrum.hpp"

namespace balancer {
namespace {

double rms(const std::vector<double>& v) {
  double sum = 0.0;
  for (const double x : v) sum += x * x;
  return v.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(v.size()));
}

}  // namespace

RunMetrics summarize(const std::string& controller, const RunResult& r, double steady_from_s,
                     double fs) {
  RunMetrics m;
  m.controller = controller;
  m.fell = r.fell;
  m.steady_from_s = steady_from_s;
  m.sim_speed_x_realtime = r.wall_time_s > 0.0 ? r.simulated_s / r.wall_time_s : 0.0;

  std::vector<double> tilt;
  std::vector<double> wheel;
  std::vector<double> rate;
  std::vector<double> volts;
  std::size_t backlash = 0;
  std::size_t open = 0;
  std::size_t contacts = 0;
  std::vector<double> contact_speeds;
  for (const TraceSample& s : r.trace) {
    if (s.t_s < steady_from_s) continue;
    tilt.push_back(s.tilt_rad);
    wheel.push_back(s.wheel_rad);
    rate.push_back(s.tilt_rate_rad_s);
    volts.push_back(s.voltage_applied_V);
    backlash += s.est_backlash_mode ? 1 : 0;
    open += s.gap_open ? 1 : 0;
    contacts += static_cast<std::size_t>(s.gear_contacts);
    if (s.gear_contacts > 0) contact_speeds.push_back(s.gear_contact_speed_rad_s);
  }
  if (static_cast<double>(tilt.size()) < fs) {
    // A fall before the steady part: report the whole run's extent so the table still says so.
    m.tilt_p2p_rad = HUGE_VAL;
    return m;
  }
  const auto [lo, hi] = std::minmax_element(tilt.begin(), tilt.end());
  m.tilt_p2p_rad = *hi - *lo;
  const auto [wlo, whi] = std::minmax_element(wheel.begin(), wheel.end());
  m.wheel_p2p_rad = *whi - *wlo;
  m.tilt_rms_rad = rms(tilt);
  m.rate_rms_rad_s = rms(rate);
  m.control_rms_v = rms(volts);
  const auto n = static_cast<double>(tilt.size());
  m.backlash_mode_fraction = static_cast<double>(backlash) / n;
  m.gap_open_fraction = static_cast<double>(open) / n;
  m.gear_contacts_per_s = static_cast<double>(contacts) / (n / fs);
  if (!contact_speeds.empty()) {
    auto mid = contact_speeds.begin() + static_cast<std::ptrdiff_t>(contact_speeds.size() / 2);
    std::nth_element(contact_speeds.begin(), mid, contact_speeds.end());
    m.contact_speed_median_rad_s = *mid;
    m.contact_speed_max_rad_s = *std::max_element(contact_speeds.begin(), contact_speeds.end());
  }
  const Spectrum spectrum = amplitude_spectrum(rate, fs);
  const SpectralPeak peak = highest_peak(spectrum, 10.0, fs / 2.0);
  m.resonance_hz = peak.frequency_hz;
  m.resonance_amplitude_db = peak.amplitude_db;
  m.band_30_40hz_db = highest_peak(spectrum, 30.0, 40.0).amplitude_db;
  return m;
}

Comparison compare_controllers(const SimulationSetup& c, const RunOptions& o) {
  Comparison out;
  for (const auto kind : kAllControllers) {
    auto controller = make_controller(kind, c.robot, c.control);
    out.names.emplace_back(to_string(kind));
    out.runs.push_back(run_closed_loop(c, *controller, o));
    out.metrics.push_back(summarize(out.names.back(), out.runs.back(), c.simulation.steady_start_s,
                                    1.0 / c.control.period_s));
  }
  return out;
}

}  // namespace balancer
