#pragma once
// Physical parameters of a two-wheeled balancing robot with a backlash gear.
// One struct, read from the robot's YAML file, shared by the nonlinear model (sim/) and the
// linear design model (control/) so the two cannot drift apart.

namespace balancer {

/// Physical parameters. All SI; angles in rad. "motor side" = before the gear, "wheel side" =
/// after.
struct RobotParams {
  // Body (pendulum), paper nomenclature mp, lg, Jp.
  double body_mass_kg = 0.0;
  double com_height_m = 0.0;       ///< axle to centre of gravity
  double body_inertia_kgm2 = 0.0;  ///< about the centre of gravity (eq. 1 adds mp*lg^2)
  // Wheels, per wheel: mw, rw, Jw.
  double wheel_mass_kg = 0.0;
  double wheel_radius_m = 0.0;
  double wheel_inertia_kgm2 = 0.0;
  int motor_count = 2;  ///< identical drives, commanded alike (planar model)
  // DC motor, per motor, motor side: Ra, La, Ke, Kt, b.
  double armature_resistance_ohm = 0.0;
  double armature_inductance_H = 0.0;  ///< 0 makes the current algebraic
  double back_emf_V_s_per_rad = 0.0;
  double torque_constant_Nm_per_A = 0.0;
  double viscous_friction_Nm_s_per_rad = 0.0;
  double rotor_inertia_at_wheel_kgm2 = 0.0;  ///< Jm: rotor inertia reflected through the gear
  // Gear with backlash.
  double gear_ratio = 1.0;                  ///< motor turns per wheel turn (18)
  double backlash_gap_motor_rad = 0.0;      ///< 2*alpha, total gap in motor angle
  double shaft_stiffness_Nm_per_rad = 0.0;  ///< ks, wheel side, per drive (sandwich model)
  double shaft_damping_Nm_s_per_rad = 0.0;  ///< cs, wheel side, per drive (sandwich model)
  double imu_height_m = 0.1;                ///< IMU above the axle, on the body's axis
  double gravity_mps2 = 9.81;

  /// Rotor inertia of one motor about its own axis (motor side).
  [[nodiscard]] double rotor_inertia_kgm2() const noexcept {
    return rotor_inertia_at_wheel_kgm2 / (gear_ratio * gear_ratio);
  }
  /// Half the gap (alpha), motor side.
  [[nodiscard]] double half_gap_motor_rad() const noexcept { return 0.5 * backlash_gap_motor_rad; }
};

}  // namespace balancer
