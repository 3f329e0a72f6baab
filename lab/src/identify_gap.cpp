#include "balancer/lab/identify_gap.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <vector>

#include "balancer/control/controllers.hpp"
#include "balancer/lab/parallel.hpp"
#include "balancer/lab/sweep.hpp"

namespace balancer {

GapIdentification identify_gap(const SimulationSetup& c, RunOptions o, const GapDither& dither) {
  validate(dither);
  o.gap_dither = dither;
  o.gap_dither_from_s = 1.0;
  o.duration_s = o.gap_dither_from_s + dither.duration_s + 0.5;
  auto controller = make_controller(ControllerKind::kLoadLqr, c.robot, c.control);
  const RunResult run = run_closed_loop(c, *controller, o);

  GapIdentifier identifier(gap_identifier_params(c));
  double max_tilt = 0.0;
  for (const TraceSample& s : run.trace) {
    if (s.dither_V != 0.0) max_tilt = std::max(max_tilt, std::abs(s.tilt_rad));
    identifier.update({s.meas_motor_rad, s.meas_gyro_rad_s, s.est_gyro_bias_rad_s, s.est_tilt_rad,
                       s.est_wheel_rate_rad_s, s.dither_V});
  }
  GapIdentification out;
  out.estimate = identifier.estimate();
  out.plant_gap_rad = (o.plant_robot ? *o.plant_robot : c.robot).backlash_gap_motor_rad;
  out.error = out.estimate.gap_rad / out.plant_gap_rad - 1.0;
  out.fell = run.fell;
  out.max_tilt_rad = max_tilt;
  return out;
}

std::string gap_identification_markdown(const SimulationSetup& c, std::uint64_t first_seed,
                                        std::uint64_t last_seed, unsigned jobs) {
  struct Job {
    const SweepVariant* variant;
    BacklashModelKind plant;
    std::uint64_t seed;
    GapIdentification result;
  };
  std::vector<Job> jobs_list;
  for (const auto& v : sweep_variants()) {
    for (const auto plant : sweep_plants(v)) {
      if (plant == BacklashModelKind::kNone) continue;  // no gap to find
      for (auto seed = first_seed; seed <= last_seed; ++seed)
        jobs_list.push_back({&v, plant, seed, {}});
    }
  }
  const GapDither dither;
  parallel_for(jobs_list.size(), jobs, [&](std::size_t i) {
    Job& j = jobs_list[i];
    RunOptions o = default_run_options(c);
    o.plant = j.plant;
    o.seed = j.seed;
    RobotParams robot = c.robot;
    j.variant->apply(robot);
    o.plant_robot = robot;
    j.result = identify_gap(c, o, dither);
  });

  auto fmt = [](const char* f, double v) {
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return std::string(b);
  };
  std::ostringstream md;
  md << "The routine as `balancer-lab identify-gap` runs it: load-lqr balances, the dither (+-"
     << dither.amplitude_V << " V, then +-" << 2.0 * dither.amplitude_V
     << " V, alternating every second, at " << dither.frequency_hz << " Hz) runs for "
     << dither.duration_s << " s from 1 s, seeds " << first_seed << "-" << last_seed
     << "; the identifier is designed on the shipped robot while the plant's robot is moved as "
        "the row says. Error: the estimate over the plant's gap, minus 1; worst: the largest in "
        "size.\n\n"
     << "| plant's robot | plant | gap (rad, motor side) | method | error, median | error, worst "
        "| within +-10 % | fell | largest tilt (rad) |\n|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < jobs_list.size();) {
    std::size_t k = i;
    std::vector<double> errors;
    std::map<std::string, int> methods;
    int fell = 0, within = 0;
    double tilt = 0.0;
    for (; k < jobs_list.size() && jobs_list[k].variant == jobs_list[i].variant &&
           jobs_list[k].plant == jobs_list[i].plant;
         ++k) {
      const GapIdentification& r = jobs_list[k].result;
      const double e = std::isfinite(r.error) ? r.error : 1e9;  // no estimate: the worst
      errors.push_back(e);
      ++methods[to_string(r.estimate.method)];
      fell += r.fell ? 1 : 0;
      tilt = std::max(tilt, r.max_tilt_rad);
      within += std::abs(e) <= 0.1 ? 1 : 0;
    }
    std::vector<double> sorted = errors;
    std::sort(sorted.begin(), sorted.end());
    const std::size_t n = sorted.size();
    const double median = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
    const double worst = *std::max_element(
        errors.begin(), errors.end(), [](double a, double b) { return std::abs(a) < std::abs(b); });
    std::string method;
    for (const auto& [name, count] : methods)
      method += (method.empty() ? "" : ", ") + name + " " + std::to_string(count);
    const auto show = [&](double e) {
      return e >= 1e9 ? std::string("none") : fmt("%+.1f %%", 100.0 * e);
    };
    md << "| " << jobs_list[i].variant->title << " | " << to_string(jobs_list[i].plant) << " | "
       << fmt("%.3f", jobs_list[i].result.plant_gap_rad) << " | " << method << " | " << show(median)
       << " | " << show(worst) << " | " << within << " of " << n << " | " << fell << " | "
       << fmt("%.3f", tilt) << " |\n";
    i = k;
  }
  return md.str();
}

}  // namespace balancer
