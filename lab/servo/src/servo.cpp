#include "balancer/servo/servo.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "balancer/signal/spectrum.hpp"

namespace balancer {

PidParams pid_from(const ZnGains& z, double period_s) {
  PidParams p;
  p.kp = z.kp;
  p.ki = z.ki;
  p.kd = z.kd;
  p.derivative_filter_s = z.td_s / 10.0;
  p.output_min = -1e9;  // no actuator limit unless asked for
  p.output_max = 1e9;
  p.period_s = period_s;
  return p;
}

ServoTrace run_servo(ServoPlant& plant, const ServoSetup& s) {
  if (!(s.duration_s > 0.0)) throw std::invalid_argument("duration must be > 0");
  if (std::abs(plant.period_s() - s.pid.period_s) > 1e-12)
    throw std::invalid_argument("the PID's period differs from the plant's");
  Pid pid(s.pid);
  ServoTrace tr;
  const auto n = static_cast<std::size_t>(std::lround(s.duration_s / s.pid.period_s));
  for (auto* v : {&tr.t, &tr.r, &tr.y, &tr.y_true, &tr.u, &tr.ub}) v->reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * s.pid.period_s;
    const double y = plant.measure();
    const double u = pid.step_weighted(s.setpoint, y);  // eq. 1 (b = c = 1) or eq. 4 (b = c = 0)
    tr.t.push_back(t);
    tr.r.push_back(s.setpoint);
    tr.y.push_back(y);
    tr.y_true.push_back(plant.output());
    tr.u.push_back(u);
    plant.step(u, s.load_time_s >= 0.0 && t >= s.load_time_s ? s.load : 0.0);
    tr.ub.push_back(plant.backlash_output());
  }
  return tr;
}

ServoTrace run_servo(const TransferFunction& g, const ServoSetup& s) {
  TfPlant plant(g, {s.pid.period_s, s.backlash_deadband, s.noise_std, s.seed});
  return run_servo(plant, s);
}

StepMetrics step_metrics(const ServoTrace& tr, const ServoSetup& s) {
  StepMetrics m;
  const double r = s.setpoint;
  const std::size_t n = tr.t.size();
  const double h = s.pid.period_s;
  std::size_t end = n;  // the step response ends where the load step begins
  if (s.load_time_s >= 0.0) {
    end = static_cast<std::size_t>(std::lower_bound(tr.t.begin(), tr.t.end(), s.load_time_s) -
                                   tr.t.begin());
  }
  for (std::size_t k = 0; k < n; ++k) m.iae += std::abs(r - tr.y_true[k]) * h;
  if (r != 0.0 && end > 0) {
    double t10 = -1.0, t90 = -1.0, peak = tr.y_true[0];
    std::size_t peak_k = 0;
    for (std::size_t k = 0; k < end; ++k) {
      const double y = tr.y_true[k] / r;
      if (t10 < 0.0 && y >= 0.1) t10 = tr.t[k];
      if (t90 < 0.0 && y >= 0.9) t90 = tr.t[k];
      if (tr.y_true[k] / r > peak / r) {
        peak = tr.y_true[k];
        peak_k = k;
      }
      if (std::abs(tr.y_true[k] - r) > 0.02 * std::abs(r)) m.settling_time_s = tr.t[k] + h;
    }
    m.rise_time_s = t10 >= 0.0 && t90 >= 0.0 ? t90 - t10 : std::nan("");
    m.peak_time_s = tr.t[peak_k];
    m.overshoot_pct = std::max(0.0, (peak - r) / r * 100.0);
    if (m.settling_time_s >= tr.t[end - 1]) m.settling_time_s = std::nan("");  // never settled
  }
  const std::size_t tail = std::max<std::size_t>(1, end / 10);
  double mean = 0.0;
  for (std::size_t k = end - tail; k < end; ++k) mean += tr.y_true[k] / static_cast<double>(tail);
  m.steady_state_error = r - mean;
  for (std::size_t k = end; k < n; ++k) {
    m.peak_error_after_load_step =
        std::max(m.peak_error_after_load_step, std::abs(r - tr.y_true[k]));
    m.iae_after_load_step += std::abs(r - tr.y_true[k]) * h;
  }
  return m;
}

std::optional<Oscillation> measure_oscillation(const std::vector<double>& t,
                                               const std::vector<double>& x, double floor) {
  const std::size_t from = x.size() / 2;
  if (x.size() < 4) return std::nullopt;
  const auto [lo, hi] = std::minmax_element(x.begin() + static_cast<std::ptrdiff_t>(from), x.end());
  Oscillation o;
  o.amplitude = (*hi - *lo) / 2.0;
  if (!(o.amplitude > floor)) return std::nullopt;
  const double mid = (*hi + *lo) / 2.0;
  std::vector<double> ups;
  for (std::size_t k = from + 1; k < x.size(); ++k) {
    if (x[k - 1] < mid && x[k] >= mid) {  // interpolated upward crossing
      ups.push_back(t[k - 1] + (t[k] - t[k - 1]) * (mid - x[k - 1]) / (x[k] - x[k - 1]));
    }
  }
  if (ups.size() < 3) return std::nullopt;
  o.period_s = (ups.back() - ups.front()) / static_cast<double>(ups.size() - 1);
  return o;
}

std::optional<SimulatedLimitCycle> simulate_limit_cycle(const TransferFunction& g,
                                                        const PidParams& pid, double deadband,
                                                        double duration_s) {
  ServoSetup s;
  s.pid = pid;
  s.duration_s = duration_s;
  s.backlash_deadband = deadband;
  const ServoTrace tr = run_servo(g, s);
  const auto u = measure_oscillation(tr.t, tr.u, 1e-3 * deadband);
  const auto y = measure_oscillation(tr.t, tr.y_true, 1e-6 * deadband);
  if (!u || !y) return std::nullopt;
  return SimulatedLimitCycle{u->amplitude, y->amplitude, u->period_s};
}

Oscillation first_harmonic(const std::vector<double>& t, const std::vector<double>& x) {
  const std::size_t from = x.size() / 2;
  const std::size_t n = x.size() - from;
  if (n < 8) throw std::invalid_argument("first_harmonic: too few samples");
  const double h = t[1] - t[0];
  std::vector<double> tail(x.begin() + static_cast<std::ptrdiff_t>(from), x.end());
  double mean = 0.0;
  for (const double v : tail) mean += v / static_cast<double>(n);
  for (double& v : tail) v -= mean;
  const double span = static_cast<double>(n) * h;
  const SpectralPeak coarse = highest_peak(amplitude_spectrum(tail, 1.0 / h), 1.5 / span, 0.5 / h);
  const auto projection = [&](double f) {
    std::complex<double> acc = 0.0;
    for (std::size_t k = 0; k < n; ++k)
      acc += tail[k] * std::polar(1.0, -2.0 * std::numbers::pi * f * static_cast<double>(k) * h);
    return std::abs(acc);
  };
  // Golden-section search for the projection's maximum within +-1.5 bins of the coarse peak.
  double lo = std::max(0.5 / span, coarse.frequency_hz - 1.5 / span);
  double hi = coarse.frequency_hz + 1.5 / span;
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
  double fa = projection(a), fb = projection(b);
  for (int i = 0; i < 60; ++i) {
    if (fa > fb) {
      hi = b;
      b = a;
      fb = fa;
      a = hi - g * (hi - lo);
      fa = projection(a);
    } else {
      lo = a;
      a = b;
      fa = fb;
      b = lo + g * (hi - lo);
      fb = projection(b);
    }
  }
  const double f = 0.5 * (lo + hi);
  Oscillation o;
  o.period_s = 1.0 / f;
  o.amplitude = 2.0 * projection(f) / static_cast<double>(n);
  return o;
}

RelayResult relay_experiment(ServoPlant& plant, const RelaySetup& s) {
  if (!(s.relay > 0.0)) throw std::invalid_argument("relay amplitude h must be > 0");
  if (!(s.hysteresis >= 0.0)) throw std::invalid_argument("hysteresis must be >= 0");
  const auto n = static_cast<std::size_t>(std::lround(s.duration_s / plant.period_s()));
  std::vector<double> t, y;
  t.reserve(n);
  y.reserve(n);
  double u = s.relay;
  for (std::size_t k = 0; k < n; ++k) {
    const double measured = plant.measure();
    const double e = -measured;  // setpoint 0
    if (e > s.hysteresis) u = s.relay;
    if (e < -s.hysteresis) u = -s.relay;
    t.push_back(static_cast<double>(k) * plant.period_s());
    y.push_back(measured);  // what an experiment on hardware sees, noise and all
    plant.step(u, 0.0);
  }
  const auto peak = measure_oscillation(t, y, 1e-12);
  if (!peak) throw std::runtime_error("relay experiment: no steady oscillation formed");
  const Oscillation f = first_harmonic(t, y);
  RelayResult r;
  r.amplitude = f.amplitude;
  r.peak_amplitude = peak->amplitude;
  r.period_s = f.period_s;
  r.ku = 4.0 * s.relay / (std::numbers::pi * f.amplitude);
  r.tu_s = f.period_s;
  return r;
}

RelayResult relay_experiment(const TransferFunction& g, const RelaySetup& s) {
  TfPlant plant(g, {s.period_s, s.backlash_deadband, s.noise_std, s.seed});
  return relay_experiment(plant, s);
}

}  // namespace balancer
