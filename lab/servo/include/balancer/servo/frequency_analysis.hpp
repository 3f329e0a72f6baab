#pragma once
// Frequency-domain tools for loops with backlash: the ultimate point of a plant, the
// Ziegler-Nichols rules built on it, the describing function of backlash (seed 001, eq. 3) and the
// harmonic-balance prediction of limit cycles, G(jw) C(jw) = -1/N(a).

#include <complex>
#include <optional>
#include <vector>

#include "balancer/control/pid.hpp"
#include "balancer/servo/transfer_function.hpp"

namespace balancer {

/// Where the plant's phase first reaches -180 deg (lowest frequency): wu, Ku = 1/|G(j wu)|,
/// Tu = 2 pi / wu.
struct UltimatePoint {
  double wu_rad_s = 0.0;
  double ku = 0.0;
  double tu_s = 0.0;
};
/// The phase is unwrapped along a logarithmic sweep from 1e-6 to 1e6 rad/s to bracket the first
/// crossing of -180 deg, which is then solved by bisection to machine precision. Throws
/// std::invalid_argument when the phase never reaches -180 deg (e.g. a first-order plant
/// without delay) or the static gain is not positive.
[[nodiscard]] UltimatePoint ultimate_point(const TransferFunction& g);

/// Ziegler-Nichols frequency-response rules in the form of the seed's Table 1 (Astrom &
/// Hagglund's): P 0.5 Ku; PI 0.4 Ku, Ti 0.8 Tu; PID 0.6 Ku, Ti 0.5 Tu, Td 0.125 Tu.
/// ki = kp / Ti, kd = kp * Td.
struct ZnGains {
  double kp = 0.0, ti_s = 0.0, td_s = 0.0, ki = 0.0, kd = 0.0;
};
struct ZnRules {
  ZnGains p, pi, pid;
};
[[nodiscard]] ZnRules ziegler_nichols(const UltimatePoint& u) noexcept;

/// Describing function of backlash with dead band d (the whole width of the gap) for an input
/// a sin(wt), seed eq. 3. For a = d/2 the output just stops moving: N = 0. Throws
/// std::invalid_argument for a < d/2 (the output never moves; -1/N is undefined), d < 0 or a <= 0.
[[nodiscard]] std::complex<double> backlash_describing_function(double deadband, double amplitude);

/// C(jw) of the PID kp + ki/(jw) + kd jw/(Tf jw + 1), as Pid implements it.
[[nodiscard]] std::complex<double> pid_at_frequency(const PidParams& p, double w_rad_s) noexcept;

/// A solution of G(jw) C(jw) N(a) = -1: amplitude a of the backlash's input (the controller
/// output), frequency, and whether the describing-function criterion says the oscillation
/// sustains itself (stable limit cycle: a small increase of a moves -1/N(a) out of the region the
/// Nyquist curve encircles).
struct LimitCycle {
  double amplitude = 0.0;  ///< of the controller output u, at the backlash's input
  double w_rad_s = 0.0;
  double period_s = 0.0;
  double output_amplitude = 0.0;  ///< of the plant output: a |N(a)| |G(jw)|
  bool stable = false;
};
/// All intersections of the loop's Nyquist curve with the -1/N locus of a backlash of dead band
/// d, found by sweeping w (logarithmically, 1e-4..1e4 rad/s) and solving each bracket by
/// bisection. Empty: no limit cycle predicted.
[[nodiscard]] std::vector<LimitCycle> predict_limit_cycles(const TransferFunction& g,
                                                           const PidParams& pid, double deadband);

}  // namespace balancer
