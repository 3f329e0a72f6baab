#include "balancer/servo/ball_screw.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace balancer {

BallScrewTable::BallScrewTable(const BallScrewParams& p, std::uint64_t seed)
    : p_(p), to_linear_(p.lead_m / (2.0 * std::numbers::pi)), rng_(seed) {
  const std::pair<const char*, double> positive[] = {
      {"resistance_ohm", p.resistance_ohm},
      {"inductance_H", p.inductance_H},
      {"torque_constant_Nm_per_A", p.torque_constant_Nm_per_A},
      {"back_emf_V_s_per_rad", p.back_emf_V_s_per_rad},
      {"rotor_inertia_kgm2", p.rotor_inertia_kgm2},
      {"supply_V", p.supply_V},
      {"lead_m", p.lead_m},
      {"axial_stiffness_N_per_m", p.axial_stiffness_N_per_m},
      {"table_mass_kg", p.table_mass_kg},
      {"period_s", p.period_s}};
  for (const auto& [name, v] : positive) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("ball screw: ") + name + " must be > 0");
  }
  const std::pair<const char*, double> non_negative[] = {
      {"motor_viscous_Nm_s_per_rad", p.motor_viscous_Nm_s_per_rad},
      {"screw_inertia_kgm2", p.screw_inertia_kgm2},
      {"contact_damping_N_s_per_m", p.contact_damping_N_s_per_m},
      {"backlash_m", p.backlash_m},
      {"table_viscous_N_s_per_m", p.table_viscous_N_s_per_m},
      {"encoder_resolution_m", p.encoder_resolution_m},
      {"noise_std_m", p.noise_std_m}};
  for (const auto& [name, v] : non_negative) {
    if (!(v >= 0.0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("ball screw: ") + name + " must be >= 0");
  }
  if (p.substeps < 1) throw std::invalid_argument("ball screw: substeps must be >= 1");
}

double BallScrewTable::nut_m() const noexcept {
  return s_[1] * to_linear_;
}

bool BallScrewTable::in_contact() const noexcept {
  return std::abs(nut_m() - s_[3]) > p_.backlash_m / 2.0;
}

double BallScrewTable::contact_force(const State& s) const noexcept {
  const double gap = s[1] * to_linear_ - s[3];
  const double half = p_.backlash_m / 2.0;
  if (std::abs(gap) <= half) return 0.0;
  const double compression = gap > 0.0 ? gap - half : gap + half;
  const double f = p_.axial_stiffness_N_per_m * compression +
                   p_.contact_damping_N_s_per_m * (s[2] * to_linear_ - s[4]);
  // The flanks push, never pull: damping cannot stick them together.
  return compression > 0.0 ? std::max(f, 0.0) : std::min(f, 0.0);
}

BallScrewTable::State BallScrewTable::derivative(const State& s, double volts,
                                                 double load) const noexcept {
  const double f = contact_force(s);
  const double j = p_.rotor_inertia_kgm2 + p_.screw_inertia_kgm2;
  State d;
  d[0] = (volts - p_.resistance_ohm * s[0] - p_.back_emf_V_s_per_rad * s[2]) / p_.inductance_H;
  d[1] = s[2];
  d[2] =
      (p_.torque_constant_Nm_per_A * s[0] - p_.motor_viscous_Nm_s_per_rad * s[2] - to_linear_ * f) /
      j;
  d[3] = s[4];
  d[4] = (f - p_.table_viscous_N_s_per_m * s[4] - load) / p_.table_mass_kg;
  return d;
}

void BallScrewTable::step(double u, double load) noexcept {
  const double volts = std::clamp(u, -p_.supply_V, p_.supply_V);
  const double h = p_.period_s / p_.substeps;
  for (int k = 0; k < p_.substeps; ++k) {
    const auto add = [](const State& a, const State& b, double w) {
      State r;
      for (std::size_t i = 0; i < r.size(); ++i) r[i] = a[i] + w * b[i];
      return r;
    };
    const State k1 = derivative(s_, volts, load);
    const State k2 = derivative(add(s_, k1, h / 2.0), volts, load);
    const State k3 = derivative(add(s_, k2, h / 2.0), volts, load);
    const State k4 = derivative(add(s_, k3, h), volts, load);
    for (std::size_t i = 0; i < s_.size(); ++i)
      s_[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
  }
}

double BallScrewTable::measure() noexcept {
  double x = s_[3];
  if (p_.encoder_resolution_m > 0.0)
    x = std::floor(x / p_.encoder_resolution_m) * p_.encoder_resolution_m;
  return x + (p_.noise_std_m > 0.0 ? p_.noise_std_m * noise_(rng_) : 0.0);
}

}  // namespace balancer
