#include "balancer/sim/disturbance.hpp"

#include <algorithm>
#include <random>
#include <stdexcept>

namespace balancer {

DisturbanceSequence::DisturbanceSequence(const DisturbanceParams& p, double duration_s,
                                         std::uint64_t seed)
    : duration_s_(p.push_duration_s) {
  if (!(p.mean_interval_s > 0.0) || !(p.push_duration_s > 0.0) || p.torque_std_Nm < 0.0 ||
      p.first_push_s < 0.0) {
    throw std::invalid_argument("disturbance: interval and duration must be > 0, torque std >= 0");
  }
  // A generator of its own (seed mixed), so the pushes do not depend on how much noise the
  // sensors drew before.
  std::mt19937_64 rng(seed ^ 0x9E3779B97F4A7C15ULL);
  std::exponential_distribution<double> gap(1.0 / p.mean_interval_s);
  std::normal_distribution<double> torque(0.0, p.torque_std_Nm);
  for (double t = p.first_push_s; t < duration_s; t += std::max(gap(rng), p.push_duration_s)) {
    pushes_.push_back({t, torque(rng)});
  }
}

double DisturbanceSequence::torque_Nm(double t) const noexcept {
  auto it = std::upper_bound(pushes_.begin(), pushes_.end(), t,
                             [](double v, const Push& push) { return v < push.start_s; });
  if (it == pushes_.begin()) return 0.0;
  --it;
  return t < it->start_s + duration_s_ ? it->torque_Nm : 0.0;
}

}  // namespace balancer
