#include "balancer/estimation/gap_identifier.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace balancer {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t kDwellSamples =
    20;                               ///< a turning point held this long is a flank, not a rebound
constexpr std::size_t kMinJumps = 5;  ///< per amplitude level
constexpr std::size_t kMinRebounds = 20;
constexpr double kTrim = 0.3;  ///< of the median: below, a swing that turned inside the gap

// Solves the 3x3 symmetric system a x = b by Cramer's rule; returns x[2] (NaN if singular).
double third_unknown(const double a[3][3], const double b[3]) noexcept {
  auto det = [](const double m[3][3]) {
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  };
  const double d = det(a);
  if (!(std::abs(d) > 1e-300)) return kNaN;
  double m[3][3];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m[i][j] = j == 2 ? b[i] : a[i][j];
  }
  return det(m) / d;
}

}  // namespace

const char* to_string(GapMethod m) noexcept {
  switch (m) {
    case GapMethod::kNone:
      return "none";
    case GapMethod::kPlateaus:
      return "plateaus";
    case GapMethod::kRebounds:
      return "rebounds";
  }
  return "?";
}

GapIdentifierParams gap_identifier_params(const RobotParams& r, double period_s,
                                          double turn_hysteresis_rad) {
  GapIdentifierParams p;
  p.period_s = period_s;
  p.gear_ratio = r.gear_ratio;
  p.model = axle_momentum_model(r);
  p.turn_hysteresis_rad = turn_hysteresis_rad;
  // The body and wheels against a torque pair across the gear (the relative coordinate w - p of
  // their upright mass matrix, wheel side), reflected to one motor.
  const double n = r.motor_count;
  const double m_pp = r.body_inertia_kgm2 + r.body_mass_kg * r.com_height_m * r.com_height_m;
  const double m_pw = r.body_mass_kg * r.wheel_radius_m * r.com_height_m;
  const double m_ww = (r.body_mass_kg + n * r.wheel_mass_kg) * r.wheel_radius_m * r.wheel_radius_m +
                      n * r.wheel_inertia_kgm2;
  const double inverse_load_wheel_side = (m_ww + 2.0 * m_pw + m_pp) / (m_pp * m_ww - m_pw * m_pw);
  const double inverse_load = inverse_load_wheel_side * n * r.gear_ratio * r.gear_ratio;
  const double k = r.shaft_stiffness_Nm_per_rad / (r.gear_ratio * r.gear_ratio);
  p.contact_frequency_rad_s = std::sqrt(k * (1.0 / r.rotor_inertia_kgm2() + inverse_load));
  return p;
}

GapIdentifier::GapIdentifier(const GapIdentifierParams& p) : p_(p) {
  auto bad = [](const char* what) {
    return std::invalid_argument(std::string("GapIdentifier: ") + what);
  };
  if (!(p.period_s > 0.0) || !(p.gear_ratio > 0.0)) throw bad("period and gear ratio must be > 0");
  if (!(p.model.wheel_rate_kgm2 > 0.0) || !(p.model.tilt_rate_kgm2 > 0.0))
    throw bad("the momentum model's inertias must be > 0");
  if (!(p.contact_frequency_rad_s > 0.0)) throw bad("the contact frequency must be > 0");
  if (!(p.turn_hysteresis_rad > 0.0)) throw bad("the turning-point hysteresis must be > 0");
  if (!(p.plateau_from_s >= 0.0 && p.plateau_to_s > p.plateau_from_s + 2.0 * p.period_s))
    throw bad("the plateau window must span at least two periods");
  reset();
}

void GapIdentifier::reset() noexcept {
  tilt_ = gravity_ = gravity2_ = cos_term_ = 0.0;
  previous_rate_ = gyro_bias_ = 0.0;
  samples_ = 0;
  dither_sign_ = dither_level_ = low_level_ = 0.0;
  reversal_at_ = -1;
  previous_ = current_ = Window{};
  previous_level_ = 0.0;
  jumps_low_ = jumps_high_ = rebounds_ = Store{};
  rebound_tips_ = 0;
  reversals_ = 0;
  estimate_ = GapEstimate{};
  estimate_.gap_rad = estimate_.plateau_gap_rad = estimate_.rebound_gap_rad = kNaN;
}

void GapIdentifier::update(const GapSample& s) noexcept {
  if (s.dither_V == 0.0 || !std::isfinite(s.dither_V)) return;
  const double dt = p_.period_s;
  const double n = p_.gear_ratio;
  const AxleMomentumModel& m = p_.model;
  // The bias as the routine starts, held: the tilt filter's estimate moves with the dither's
  // accelerations, and the tilt term's weight n (a_p / a_w + 1) is about 355. A constant error
  // is a line in phi, which the fits take out.
  if (samples_ == 0) gyro_bias_ = s.gyro_bias_rad_s;
  const double rate = s.gyro_rad_s - gyro_bias_;
  // The integrals of phi (header): the tilt by the trapezoid rule from the first sample on.
  if (samples_ > 0) tilt_ += 0.5 * dt * (rate + previous_rate_);
  previous_rate_ = rate;
  gravity_ += dt * m.gravity_Nm * std::sin(s.tilt_rad);
  gravity2_ += dt * gravity_;
  cos_term_ += dt * m.coupling_kgm2 * (std::cos(s.tilt_rad) - 1.0) * (rate + s.wheel_rate_rad_s);
  const double a_w = m.wheel_rate_kgm2;
  const double phi = s.motor_angle_rad * (1.0 + n * m.rotor_kgm2 / a_w) -
                     n / a_w * (gravity2_ - cos_term_) + n * (m.tilt_rate_kgm2 / a_w + 1.0) * tilt_;

  plateau_sample(phi, s.dither_V);
  ring_[static_cast<std::size_t>(samples_) % kWindow] = phi;
  ++samples_;
  estimate_.dither_s = static_cast<double>(samples_) * dt;
  if (samples_ >= static_cast<long>(kWindow) && samples_ % static_cast<long>(kHop) == 0) {
    rebound_analysis();
    refresh_estimate();
  }
}

void GapIdentifier::plateau_sample(double phi, double dither_V) noexcept {
  const double sign = dither_V > 0.0 ? 1.0 : -1.0;
  if (sign != dither_sign_) {  // a reversal: a new half period, a new plateau window
    dither_sign_ = sign;
    dither_level_ = std::abs(dither_V);
    if (low_level_ == 0.0 || dither_level_ < low_level_) low_level_ = dither_level_;
    reversal_at_ = samples_;
    ++reversals_;
    current_ = Window{};
  }
  const double since = static_cast<double>(samples_ - reversal_at_) * p_.period_s;
  if (current_.complete || since < p_.plateau_from_s) return;
  if (since >= p_.plateau_to_s) {
    current_.complete = true;
    const bool same_level =
        std::abs(previous_level_ - dither_level_) <= 1e-9 * std::max(1.0, dither_level_);
    if (previous_.complete && same_level) {
      // A line plus a step through both windows, in the first one's time and phi.
      const double dt0 = current_.t0 - previous_.t0;
      const double dy0 = current_.y0 - previous_.y0;
      const Window& a = previous_;
      const Window& c = current_;
      const double t2 = c.t + c.n * dt0;
      const double tt2 = c.tt + 2.0 * dt0 * c.t + c.n * dt0 * dt0;
      const double y2 = c.y + c.n * dy0;
      const double ty2 = c.ty + dt0 * c.y + dy0 * c.t + c.n * dt0 * dy0;
      const double lhs[3][3] = {
          {a.n + c.n, a.t + t2, c.n}, {a.t + t2, a.tt + tt2, t2}, {c.n, t2, c.n}};
      const double rhs[3] = {a.y + y2, a.ty + ty2, y2};
      const double jump = std::abs(third_unknown(lhs, rhs));
      if (std::isfinite(jump)) {
        (dither_level_ < 1.5 * low_level_ ? jumps_low_ : jumps_high_).push(jump);
        refresh_estimate();
      }
    }
    previous_ = current_;
    previous_level_ = dither_level_;
    return;
  }
  if (current_.n == 0.0) {
    current_.t0 = static_cast<double>(samples_) * p_.period_s;
    current_.y0 = phi;
  }
  const double t = static_cast<double>(samples_) * p_.period_s - current_.t0;
  const double y = phi - current_.y0;
  current_.n += 1.0;
  current_.t += t;
  current_.tt += t * t;
  current_.y += y;
  current_.ty += t * y;
}

void GapIdentifier::rebound_analysis() noexcept {
  // The last kWindow samples in time order, less their least-squares line.
  const std::size_t start = static_cast<std::size_t>(samples_) % kWindow;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < kWindow; ++i) {
    const double y = ring_[(start + i) % kWindow] - ring_[start];
    psi_[i] = y;
    const auto x = static_cast<double>(i);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const auto w = static_cast<double>(kWindow);
  const double slope = (w * sxy - sx * sy) / (w * sxx - sx * sx);
  const double offset = (sy - slope * sx) / w;
  for (std::size_t i = 0; i < kWindow; ++i) psi_[i] -= offset + slope * static_cast<double>(i);

  // Turning points, each confirmed once psi is turn_hysteresis_rad back from it.
  std::size_t count = 0;
  bool rising = true;
  std::size_t at = 0;
  for (std::size_t i = 1; i < kWindow; ++i) {
    if (rising ? psi_[i] > psi_[at] : psi_[i] < psi_[at]) {
      at = i;
    } else if (std::abs(psi_[i] - psi_[at]) > p_.turn_hysteresis_rad) {
      tips_[count] = at;
      maxima_[count] = rising;
      ++count;
      rising = !rising;
      at = i;
    }
  }
  // Each analysis owns the tips in the middle kHop of its window: consecutive windows, kHop
  // apart, take each tip once. A tip's level lies between it and the nearer neighbouring tip; two
  // consecutive tips' levels (a swing from flank to flank) are 2 alpha apart.
  const std::size_t from = (kWindow - kHop) / 2;
  for (std::size_t j = 1; j + 2 < count; ++j) {
    if (tips_[j] < from || tips_[j] >= from + kHop) continue;
    const double a = level_of_tip(tips_[j], maxima_[j], tips_[j - 1], tips_[j + 1]);
    if (!std::isfinite(a)) continue;
    ++rebound_tips_;
    const double b = level_of_tip(tips_[j + 1], maxima_[j + 1], tips_[j], tips_[j + 2]);
    if (std::isfinite(b)) rebounds_.push(std::abs(a - b));
  }
}

double GapIdentifier::level_of_tip(std::size_t tip, bool is_max, std::size_t first,
                                   std::size_t last) const noexcept {
  const double sg = is_max ? 1.0 : -1.0;
  const double top = psi_[tip];
  // The level lies between the tip and the nearer of its neighbouring tips (first, last): no walk
  // below goes past them, which also bounds the work.
  const double max_depth =
      (1.0 - 1e-9) * std::min(std::abs(top - psi_[first]), std::abs(top - psi_[last]));
  // A flank held (a dwell), not a rebound: no level.
  std::size_t lo = tip, hi = tip;
  while (lo > first && std::abs(psi_[lo - 1] - top) <= p_.turn_hysteresis_rad) --lo;
  while (hi < last && std::abs(psi_[hi + 1] - top) <= p_.turn_hysteresis_rad) ++hi;
  if (hi - lo >= kDwellSamples) return kNaN;
  // The excursion beyond level L lasts longer the deeper L: find the L where it lasts pi / w_c.
  const double arc_samples = std::numbers::pi / p_.contact_frequency_rad_s / p_.period_s;
  auto width = [&](double level) {
    std::size_t i = tip, j = tip;
    while (i > first && sg * (psi_[i - 1] - level) >= 0.0) --i;
    while (j < last && sg * (psi_[j + 1] - level) >= 0.0) ++j;
    if (i == first || j == last) return std::numeric_limits<double>::infinity();
    const double left = static_cast<double>(i) - (psi_[i] - level) / (psi_[i] - psi_[i - 1]);
    const double right = static_cast<double>(j) + (psi_[j] - level) / (psi_[j] - psi_[j + 1]);
    return right - left;
  };
  double shallow = 0.0, deep = max_depth;  // rad below the tip
  if (!(width(top - sg * deep) >= arc_samples)) return kNaN;
  for (int k = 0; k < 24; ++k) {
    const double mid = 0.5 * (shallow + deep);
    (width(top - sg * mid) < arc_samples ? shallow : deep) = mid;
  }
  if (!std::isfinite(width(top - sg * deep))) return kNaN;  // ran into a neighbour
  return top - sg * 0.5 * (shallow + deep);
}

double GapIdentifier::quantile(const Store& s, double q) const noexcept {
  const std::size_t n = s.size();
  if (n == 0) return kNaN;
  std::copy(s.v.begin(), s.v.begin() + static_cast<std::ptrdiff_t>(n), scratch_.begin());
  const auto begin = scratch_.begin();
  // Linear between the order statistics around q (n - 1) (q = 0.5: the usual median).
  const double at = q * static_cast<double>(n - 1);
  const auto lo = static_cast<std::size_t>(at);
  const auto lo_it = begin + static_cast<std::ptrdiff_t>(lo);
  std::nth_element(begin, lo_it, begin + static_cast<std::ptrdiff_t>(n));
  const double a = *lo_it;
  if (lo + 1 >= n) return a;
  const double b = *std::min_element(lo_it + 1, begin + static_cast<std::ptrdiff_t>(n));
  return a + (at - static_cast<double>(lo)) * (b - a);
}

double GapIdentifier::median_uncertainty(const Store& s) const noexcept {
  // The median's standard error from the interquartile range, as for a normal sample.
  const double iqr = quantile(s, 0.75) - quantile(s, 0.25);
  return 1.2533 * iqr / 1.349 / std::sqrt(static_cast<double>(s.size()));
}

void GapIdentifier::refresh_estimate() noexcept {
  GapEstimate& e = estimate_;
  e.plateau_jumps = static_cast<int>(jumps_low_.count + jumps_high_.count);
  e.rebounds = static_cast<int>(rebound_tips_);
  e.jump_low_rad = quantile(jumps_low_, 0.5);
  e.jump_high_rad = quantile(jumps_high_, 0.5);
  e.plateau_gap_rad = kNaN;
  if (jumps_low_.size() >= kMinJumps && jumps_high_.size() >= kMinJumps) {
    // The twist under the pressing torque shows as jump(2A) > jump(A). Extrapolated to zero
    // torque only when the difference stands out of the medians' noise: the extrapolation
    // triples that noise, and a stiff drivetrain has no twist to take out.
    const double twist = e.jump_high_rad - e.jump_low_rad;
    const double noise =
        std::hypot(median_uncertainty(jumps_low_), median_uncertainty(jumps_high_));
    if (twist > 2.0 * noise) {
      e.plateau_gap_rad = e.jump_low_rad - twist;
    } else {
      merged_ = jumps_low_;
      for (std::size_t i = 0; i < jumps_high_.size(); ++i) merged_.push(jumps_high_.v[i]);
      e.plateau_gap_rad = quantile(merged_, 0.5);
    }
  }
  e.rebound_gap_rad = kNaN;
  if (rebounds_.size() >= kMinRebounds) {
    // Some swings turn inside the gap and give a fraction of it: the median of those above
    // kTrim times the overall median.
    const double all = quantile(rebounds_, 0.5);
    merged_ = Store{};
    for (std::size_t i = 0; i < rebounds_.size(); ++i) {
      if (rebounds_.v[i] > kTrim * all) merged_.push(rebounds_.v[i]);
    }
    e.rebound_gap_rad = quantile(merged_, 0.5);
  }
  // A stiff drivetrain holds the flank after a reversal; a compliant one bounces off it.
  const bool compliant = rebound_tips_ > reversals_;
  if (compliant && std::isfinite(e.rebound_gap_rad)) {
    e.method = GapMethod::kRebounds;
    e.gap_rad = e.rebound_gap_rad;
  } else if (!compliant && std::isfinite(e.plateau_gap_rad)) {
    e.method = GapMethod::kPlateaus;
    e.gap_rad = e.plateau_gap_rad;
  } else {
    e.method = GapMethod::kNone;
    e.gap_rad = kNaN;
  }
}

}  // namespace balancer
