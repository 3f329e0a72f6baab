#include "balancer/servo/frequency_analysis.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace balancer {
namespace {

constexpr double kPi = std::numbers::pi;

/// Phase of G(jw) continued from a known phase at w_ref (valid while it turns less than pi).
double phase_from(const TransferFunction& g, double w, std::complex<double> g_ref,
                  double phase_ref) {
  return phase_ref + std::arg(g.at_frequency(w) / g_ref);
}

/// arg N(x) for x = d/a in (0, 2]: 0 at x -> 0, falls monotonically to -pi/2 at x -> 2.
double df_phase(double x) {
  return std::arg(backlash_describing_function(x, 1.0));
}

/// The x = d/a at which arg N = psi, psi in (-pi/2, 0), by bisection.
double x_for_phase(double psi) {
  double lo = 0.0, hi = 2.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (df_phase(mid) > psi ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::complex<double> loop_at(const TransferFunction& g, const PidParams& pid, double w) {
  return g.at_frequency(w) * pid_at_frequency(pid, w);
}

/// |N(x)| |L(jw)| - 1 at the x that matches the phase, or NaN where the phases cannot match.
double magnitude_residual(const TransferFunction& g, const PidParams& pid, double w,
                          double* x_out) {
  const std::complex<double> l = loop_at(g, pid, w);
  const double psi = std::arg(-1.0 / l);
  if (!(psi < 0.0 && psi > -kPi / 2.0)) return std::nan("");
  const double x = x_for_phase(psi);
  if (x_out) *x_out = x;
  return std::abs(backlash_describing_function(x, 1.0)) * std::abs(l) - 1.0;
}

}  // namespace

UltimatePoint ultimate_point(const TransferFunction& g) {
  g.validate();
  // The low-frequency asymptote K / (jw)^n must have K > 0 for Z-N's ultimate point to mean
  // anything (negative feedback with a positive gain).
  const int n = g.integrators();
  const double w0 = 1e-6;
  const std::complex<double> g0 = g.at_frequency(w0);
  const std::complex<double> k = g0 * std::pow(std::complex<double>(0.0, w0), n);
  if (!(k.real() > 0.0))
    throw std::invalid_argument("the plant's static gain is not positive: no Z-N ultimate point");
  double phase = -n * kPi / 2.0 + std::arg(k);
  std::complex<double> g_prev = g0;
  double w_prev = w0;
  const double step = std::pow(10.0, 1.0 / 400.0);
  for (double w = w0 * step; w <= 1e6; w *= step) {
    const std::complex<double> gw = g.at_frequency(w);
    const double next = phase + std::arg(gw / g_prev);
    if (next <= -kPi) {
      // Bracketed between w_prev (phase > -pi) and w: bisection on the continued phase.
      double lo = w_prev, hi = w;
      for (int i = 0; i < 200 && hi - lo > 1e-15 * hi; ++i) {
        const double mid = 0.5 * (lo + hi);
        (phase_from(g, mid, g_prev, phase) > -kPi ? lo : hi) = mid;
      }
      const double wu = 0.5 * (lo + hi);
      UltimatePoint u;
      u.wu_rad_s = wu;
      u.ku = 1.0 / std::abs(g.at_frequency(wu));
      u.tu_s = 2.0 * kPi / wu;
      return u;
    }
    phase = next;
    g_prev = gw;
    w_prev = w;
  }
  throw std::invalid_argument(
      "no phase crossover: the phase stays above -180 deg up to 1e6 rad/s (it reaches " +
      std::to_string(phase * 180.0 / kPi) +
      " deg); a plant of relative degree 1 or 2 without dead time has no ultimate point");
}

ZnRules ziegler_nichols(const UltimatePoint& u) noexcept {
  ZnRules r;
  r.p.kp = 0.5 * u.ku;
  r.pi.kp = 0.4 * u.ku;
  r.pi.ti_s = 0.8 * u.tu_s;
  r.pi.ki = r.pi.kp / r.pi.ti_s;
  r.pid.kp = 0.6 * u.ku;
  r.pid.ti_s = 0.5 * u.tu_s;
  r.pid.td_s = 0.125 * u.tu_s;
  r.pid.ki = r.pid.kp / r.pid.ti_s;
  r.pid.kd = r.pid.kp * r.pid.td_s;
  return r;
}

std::complex<double> backlash_describing_function(double deadband, double amplitude) {
  if (!(deadband >= 0.0) || !std::isfinite(deadband))
    throw std::invalid_argument("dead band d must be >= 0");
  if (!(amplitude > 0.0) || !std::isfinite(amplitude))
    throw std::invalid_argument("amplitude a must be > 0");
  const double x = deadband / amplitude;  // eq. 3 depends on d/a only
  if (x > 2.0) {
    throw std::invalid_argument("amplitude a = " + std::to_string(amplitude) +
                                " is below d/2 = " + std::to_string(deadband / 2.0) +
                                ": the backlash output never moves (N = 0, -1/N undefined)");
  }
  const double re = (kPi / 2.0 + std::asin(1.0 - x) + (1.0 - x) * std::sqrt(x * (2.0 - x))) / kPi;
  const double im = -x / kPi * (2.0 - x);
  return {re, im};
}

std::complex<double> pid_at_frequency(const PidParams& p, double w) noexcept {
  const std::complex<double> s(0.0, w);
  return p.kp + p.ki / s + p.kd * s / (p.derivative_filter_s * s + 1.0);
}

std::vector<LimitCycle> predict_limit_cycles(const TransferFunction& g, const PidParams& pid,
                                             double deadband) {
  g.validate();
  if (!(deadband > 0.0)) throw std::invalid_argument("dead band d must be > 0");
  std::vector<LimitCycle> out;
  const double step = std::pow(10.0, 1.0 / 200.0);
  double w_prev = 1e-4;
  double r_prev = magnitude_residual(g, pid, w_prev, nullptr);
  for (double w = w_prev * step; w <= 1e4; w *= step) {
    const double r = magnitude_residual(g, pid, w, nullptr);
    if (std::isfinite(r) && std::isfinite(r_prev) && (r > 0.0) != (r_prev > 0.0)) {
      double lo = w_prev, hi = w;
      const bool lo_positive = r_prev > 0.0;
      for (int i = 0; i < 200 && hi - lo > 1e-14 * hi; ++i) {
        const double mid = 0.5 * (lo + hi);
        const double rm = magnitude_residual(g, pid, mid, nullptr);
        ((rm > 0.0) == lo_positive ? lo : hi) = mid;
      }
      LimitCycle c;
      c.w_rad_s = 0.5 * (lo + hi);
      double x = 0.0;
      (void)magnitude_residual(g, pid, c.w_rad_s, &x);
      c.amplitude = deadband / x;
      c.period_s = 2.0 * kPi / c.w_rad_s;
      c.output_amplitude = c.amplitude * std::abs(backlash_describing_function(x, 1.0)) *
                           std::abs(g.at_frequency(c.w_rad_s));
      // Loeb's criterion: stable when -1/N, as a grows, leaves the side of the Nyquist curve
      // that the curve encircles (its right, travelled with increasing w).
      const double dw = c.w_rad_s * 1e-6;
      const std::complex<double> tl =
          loop_at(g, pid, c.w_rad_s + dw) - loop_at(g, pid, c.w_rad_s - dw);
      const double da = c.amplitude * 1e-6;
      const std::complex<double> tn =
          -1.0 / backlash_describing_function(deadband, c.amplitude + da) +
          1.0 / backlash_describing_function(deadband, c.amplitude - da);
      c.stable = (std::conj(tl) * tn).imag() > 0.0;
      out.push_back(c);
    }
    w_prev = w;
    r_prev = r;
  }
  return out;
}

}  // namespace balancer
