#pragma once
// The gap identification routine's excitation: a square wave added to the balancing controller's
// command, which throws the rotor across the gear's gap twice per period and then presses it on
// the far flank for the rest of each half period (estimation/gap_identifier.hpp measures the
// jumps). The amplitude alternates between A and 2A every second, so the identifier can extrapolate
// the drivetrain's twist under the pressing torque to zero torque.

namespace balancer {

struct GapDither {
  double amplitude_V = 1.5;   ///< A; the second level is 2A
  double frequency_hz = 5.0;  ///< of the square wave: reversals every 1/(2f)
  double duration_s = 10.0;   ///< then 0
};

/// Throws std::invalid_argument naming the bad field (amplitude in (0, 6] V, frequency in
/// [1, 8] Hz, duration in [1, 60] s, whole half periods per second).
void validate(const GapDither& d);

/// Realtime. The dither at t_s seconds into the routine: +-A or +-2A, 0 outside [0, duration).
[[nodiscard]] double gap_dither_V(const GapDither& d, double t_s) noexcept;

}  // namespace balancer
