#include "balancer/control/gap_dither.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace balancer {

void validate(const GapDither& d) {
  auto bad = [](const std::string& what) { return std::invalid_argument("gap dither: " + what); };
  if (!(d.amplitude_V > 0.0 && d.amplitude_V <= 6.0))
    throw bad("amplitude_V must be within (0, 6] V (the second level is twice it), got " +
              std::to_string(d.amplitude_V));
  if (!(d.frequency_hz >= 1.0 && d.frequency_hz <= 8.0))
    throw bad(
        "frequency_hz must be within [1, 8] Hz (each half period holds the crossing and "
        "the identifier's 15-60 ms plateau window), got " +
        std::to_string(d.frequency_hz));
  const double half_periods_per_s = 2.0 * d.frequency_hz;
  if (std::abs(half_periods_per_s - std::round(half_periods_per_s)) > 1e-9)
    throw bad("frequency_hz must give whole half periods per second (2f an integer), got " +
              std::to_string(d.frequency_hz));
  if (!(d.duration_s >= 1.0 && d.duration_s <= 60.0))
    throw bad("duration_s must be within [1, 60] s, got " + std::to_string(d.duration_s));
}

double gap_dither_V(const GapDither& d, double t_s) noexcept {
  if (!(t_s >= 0.0) || t_s >= d.duration_s) return 0.0;
  constexpr double kEdge = 1e-9;  // k * period lands a hair below a boundary
  const auto half_period = static_cast<long>(std::floor(t_s * 2.0 * d.frequency_hz + kEdge));
  const auto second = static_cast<long>(std::floor(t_s + kEdge));
  const double amplitude = second % 2 == 0 ? d.amplitude_V : 2.0 * d.amplitude_V;
  return half_period % 2 == 0 ? amplitude : -amplitude;
}

}  // namespace balancer
