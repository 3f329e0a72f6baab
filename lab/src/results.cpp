#include "balancer/lab/results.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <vector>

#include "balancer/control/controllers.hpp"
#include "balancer/lab/closed_loop.hpp"
#include "balancer/lab/metrics.hpp"

namespace balancer {
namespace {

RobotState square_wave_run(const RobotParams& p, BacklashModelKind kind, double h) {
  const RobotModel m(p, kind);
  RobotState s = m.rest_state(0.05);
  const long n = std::lround(0.5 / h);
  for (long i = 0; i < n; ++i) {
    const long half_period = std::lround(std::floor((i * h + 0.5 * h) / 0.02));
    m.step(s, {half_period % 2 == 0 ? 6.0 : -6.0, 0.0}, h);
  }
  return s;
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::vector<RunMetrics> compare(const SimulationSetup& c, BacklashModelKind plant,
                                std::uint64_t seed) {
  RunOptions o = default_run_options(c);
  o.plant = plant;
  o.seed = seed;
  return compare_controllers(c, o).metrics;
}

// Index in kAllControllers order.
enum { kLqr = 0, kPid = 1, kSwitching = 2, kWeighted = 3 };

std::string yes_no(bool b) {
  return b ? "yes" : "**no**";
}

void runs_table(std::ostringstream& md, const std::vector<RunMetrics>& runs) {
  md << "| controller | fell | tilt p2p (rad) | tilt rms (rad) | rate rms (rad/s) | resonance (Hz) "
        "| resonance (dB) | 30-40 Hz (dB) | backlash mode | gap open | V rms |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& m : runs) {
    md << "| " << m.controller << " | " << (m.fell ? "yes" : "no") << " | "
       << fmt("%.4f", m.tilt_p2p_rad) << " | " << fmt("%.4f", m.tilt_rms_rad) << " | "
       << fmt("%.4f", m.rate_rms_rad_s) << " | " << fmt("%.2f", m.resonance_hz) << " | "
       << fmt("%.2f", m.resonance_amplitude_db) << " | " << fmt("%.2f", m.band_30_40hz_db) << " | "
       << fmt("%.3f", m.backlash_mode_fraction) << " | " << fmt("%.3f", m.gap_open_fraction)
       << " | " << fmt("%.3f", m.control_rms_v) << " |\n";
  }
}

}  // namespace

StepCheck step_size_check(const RobotParams& p, BacklashModelKind kind, double h) {
  const RobotState coarse = square_wave_run(p, kind, h);
  const RobotState fine = square_wave_run(p, kind, h / 2.0);
  return {std::abs(coarse.tilt_rad - fine.tilt_rad), std::abs(coarse.wheel_rad - fine.wheel_rad),
          coarse.tilt_rad};
}

std::string results_markdown(const SimulationSetup& c) {
  std::ostringstream md;
  const SimulationConfig& sim = c.simulation;
  md << "Config `config/" << std::filesystem::path(c.source).filename().string()
     << "`; every run: " << sim.duration_s << " s from " << sim.initial_tilt_rad << " rad after a "
     << sim.estimator_warmup_s << " s estimator warm-up, seed " << sim.seed
     << ", pushes on the body (std " << sim.disturbance.torque_std_Nm << " Nm for "
     << sim.disturbance.push_duration_s << " s, every " << sim.disturbance.mean_interval_s
     << " s on average from " << sim.disturbance.first_push_s << " s), physics "
     << sim.physics_rate_hz << " Hz, control " << 1.0 / c.control.period_s
     << " Hz. Metrics over t >= " << sim.steady_start_s
     << " s (the steady part); resonance = highest FFT peak of the tilt rate above 10 Hz.\n\n";

  const BacklashModelKind plants[] = {BacklashModelKind::kSandwich, BacklashModelKind::kHysteresis,
                                      BacklashModelKind::kNone};
  std::vector<std::vector<RunMetrics>> all;
  for (const auto plant : plants) all.push_back(compare(c, plant, sim.seed));

  md << "### The paper's claims\n\n"
     << "| claim (paper, sec. V) | measure | sandwich plant | holds | hysteresis plant | holds |\n"
     << "|---|---|---|---|---|---|\n";
  auto claim = [&](const std::string& text, const std::string& measure, auto value, auto holds,
                   const char* f) {
    md << "| " << text << " | " << measure;
    for (int i = 0; i < 2; ++i)
      md << " | " << fmt(f, value(all[i])) << " | " << yes_no(holds(all[i]));
    md << " |\n";
  };
  using Runs = std::vector<RunMetrics>;
  claim(
      "LQR: tilt oscillates up to 0.4 rad peak-to-peak", "LQR tilt p2p (rad), holds if 0.2-0.6",
      [](const Runs& r) { return r[kLqr].tilt_p2p_rad; },
      [](const Runs& r) { return r[kLqr].tilt_p2p_rad >= 0.2 && r[kLqr].tilt_p2p_rad <= 0.6; },
      "%.3f");
  claim(
      "switching halves it (0.4 -> 0.2 rad)", "switching p2p / LQR p2p, holds if <= 0.6",
      [](const Runs& r) { return r[kSwitching].tilt_p2p_rad / r[kLqr].tilt_p2p_rad; },
      [](const Runs& r) { return r[kSwitching].tilt_p2p_rad <= 0.6 * r[kLqr].tilt_p2p_rad; },
      "%.2f");
  claim(
      "LQR: FFT spike near 35 Hz (structural resonance)", "LQR resonance (Hz), holds if 30-40",
      [](const Runs& r) { return r[kLqr].resonance_hz; },
      [](const Runs& r) { return r[kLqr].resonance_hz >= 30.0 && r[kLqr].resonance_hz <= 40.0; },
      "%.1f");
  claim(
      "switching: about 2 dB less at the resonance",
      "LQR - switching, 30-40 Hz peak (dB), holds if >= 2",
      [](const Runs& r) { return r[kLqr].band_30_40hz_db - r[kSwitching].band_30_40hz_db; },
      [](const Runs& r) { return r[kLqr].band_30_40hz_db - r[kSwitching].band_30_40hz_db >= 2.0; },
      "%.2f");
  claim(
      "weighted switching is the smoothest",
      "weighted tilt-rate rms / lowest of the others, holds if <= 1",
      [](const Runs& r) {
        return r[kWeighted].rate_rms_rad_s /
               std::min(
                   {r[kLqr].rate_rms_rad_s, r[kPid].rate_rms_rad_s, r[kSwitching].rate_rms_rad_s});
      },
      [](const Runs& r) {
        return r[kWeighted].rate_rms_rad_s <=
               std::min(
                   {r[kLqr].rate_rms_rad_s, r[kPid].rate_rms_rad_s, r[kSwitching].rate_rms_rad_s});
      },
      "%.2f");
  claim(
      "PID behaves like LQR (oscillations around 35 Hz)", "PID resonance (Hz), holds if 30-40",
      [](const Runs& r) { return r[kPid].resonance_hz; },
      [](const Runs& r) { return r[kPid].resonance_hz >= 30.0 && r[kPid].resonance_hz <= 40.0; },
      "%.1f");
  md << "\n";

  const char* titles[] = {
      "Sandwich plant (eq. 3-7, the lab's default; shaft at 35 Hz)",
      "Hysteresis plant (eq. 8, stiff shaft: the model the controller is designed on)",
      "No backlash (rigid gear): the reference"};
  for (int i = 0; i < 3; ++i) {
    md << "### " << titles[i] << "\n\n";
    runs_table(md, all[i]);
    md << "\n";
  }

  md << "### Over seeds 1-5: tilt p2p (rad), LQR vs weighted switching\n\n"
     << "| seed | sandwich LQR | sandwich weighted | hysteresis LQR | hysteresis weighted |\n"
     << "|---|---|---|---|---|\n";
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Runs s = compare(c, BacklashModelKind::kSandwich, seed);
    const Runs h = compare(c, BacklashModelKind::kHysteresis, seed);
    md << "| " << seed << " | " << fmt("%.4f", s[kLqr].tilt_p2p_rad) << " | "
       << fmt("%.4f", s[kWeighted].tilt_p2p_rad) << " | " << fmt("%.4f", h[kLqr].tilt_p2p_rad)
       << " | " << fmt("%.4f", h[kWeighted].tilt_p2p_rad) << " |\n";
  }
  md << "\n";

  const double h = 1.0 / sim.physics_rate_hz;
  md << "### Integrator step: " << fmt("%.0f", h * 1e6) << " us against half of it\n\n"
     << "RK4 with contact events located by bisection; a +-6 V square wave (20 ms half period) "
        "from 0.05 rad for 0.5 s, the gear crossing its gap 25 times.\n\n"
     << "| plant | final tilt (rad) | tilt change at h/2 (rad) | wheel change at h/2 (rad) |\n"
     << "|---|---|---|---|\n";
  for (const auto plant : plants) {
    const StepCheck s = step_size_check(c.robot, plant, h);
    md << "| " << to_string(plant) << " | " << fmt("%.6f", s.tilt_rad) << " | "
       << fmt("%.1e", s.tilt_change_rad) << " | " << fmt("%.1e", s.wheel_change_rad) << " |\n";
  }
  return md.str();
}

}  // namespace balancer
