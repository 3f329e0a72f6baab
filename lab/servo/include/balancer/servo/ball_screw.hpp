#pragma once
// The seed 001 table: a DC motor turning a ball screw whose nut drives a table, a two-mass system
// with backlash between nut and table. Linear coordinates at the table: the screw turns the motor
// angle into x_m = theta * lead / 2 pi; nut and table touch through the screw's axial stiffness k
// (and a contact damping c) once the gap of total width `backlash_m` is closed.
//   L di/dt = V - R i - Ke w,      J dw/dt = Kt i - b_m w - (lead / 2 pi) F,
//   m dv/dt = F - b_t v - F_load,  F = k dz(x_m - x) + c (v_m - v) in contact, 0 in the gap,
// with dz the dead zone of half-width backlash_m / 2. Integrated by RK4 on substeps.

#include <array>
#include <cstdint>
#include <random>

#include "balancer/servo/servo_plant.hpp"

namespace balancer {

struct BallScrewParams {
  // Motor (armature).
  double resistance_ohm = 0.0;
  double inductance_H = 0.0;
  double torque_constant_Nm_per_A = 0.0;
  double back_emf_V_s_per_rad = 0.0;
  double rotor_inertia_kgm2 = 0.0;
  double motor_viscous_Nm_s_per_rad = 0.0;
  double supply_V = 0.0;  ///< |V| limit of the amplifier
  // Screw.
  double lead_m = 0.0;  ///< travel per revolution
  double screw_inertia_kgm2 = 0.0;
  double axial_stiffness_N_per_m = 0.0;
  double contact_damping_N_s_per_m = 0.0;
  double backlash_m = 0.0;  ///< total width of the gap between nut and table
  // Table.
  double table_mass_kg = 0.0;
  double table_viscous_N_s_per_m = 0.0;
  // Sampling and measurement.
  double period_s = 0.001;
  int substeps = 20;
  double encoder_resolution_m = 0.0;  ///< linear scale on the table; 0: ideal
  double noise_std_m = 0.0;
};

class BallScrewTable final : public ServoPlant {
 public:
  /// Set-up: throws std::invalid_argument naming the parameter that is not positive.
  explicit BallScrewTable(const BallScrewParams& p, std::uint64_t seed = 1);
  /// The table position (m) from its linear scale: quantised, plus noise.
  [[nodiscard]] double measure() noexcept override;
  [[nodiscard]] double output() const noexcept override { return s_[3]; }
  /// u: armature voltage (limited to the supply); load: force on the table (N).
  void step(double u, double load) noexcept override;
  /// The nut's position (x_m), which the table follows when the gap is closed.
  [[nodiscard]] double backlash_output() const noexcept override { return nut_m(); }
  [[nodiscard]] double period_s() const noexcept override { return p_.period_s; }
  [[nodiscard]] double nut_m() const noexcept;
  [[nodiscard]] bool in_contact() const noexcept;

 private:
  using State = std::array<double, 5>;  ///< i, theta, w, x, v
  [[nodiscard]] State derivative(const State& s, double volts, double load) const noexcept;
  [[nodiscard]] double contact_force(const State& s) const noexcept;

  BallScrewParams p_;
  double to_linear_;  ///< lead / 2 pi
  State s_{};
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
};

}  // namespace balancer
