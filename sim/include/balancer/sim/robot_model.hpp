#pragma once
// Nonlinear planar model of the two-wheeled robot, derived by Lagrange's equations.
//
// Generalised coordinates q = [tilt theta_p, wheel theta_w (absolute), motor theta_m (relative
// to the body, motor side)]. The rotor is a degree of freedom of its own, so the gear can open:
// the gear's deflection, motor side, is  delta = theta_m - Gr*(theta_w - theta_p).
//
// Kinetic energy (n drives lumped, x = r*theta_w):
//   T = 1/2 ((n*mw + mp) r^2 + n*Jw) w'^2 + mp r lg cos(p) w' p' + 1/2 (mp lg^2 + Jp) p'^2
//       + 1/2 n*Jr (p' + m')^2,            V = mp g lg cos(p)
// Generalised forces: motor n*Kt*i - n*b*m' on theta_m; a disturbance torque on theta_p; and the
// gear torque Tg (motor side) through d(delta)/dq = G = [Gr, -Gr, 1], i.e. -G*Tg.
// Armature: La i' = V - Ra i - Ke m'   (eq. 1's electrical part; with La = 0, i is algebraic).
//
// Gear models:
//   kNone:       rigid, delta = 0 (the design model's assumptions);
//   kHysteresis: eq. 8, a stiff shaft: free flight inside |delta| < alpha, a rigid contact at
//                delta = +-alpha entered by a plastic impact and left when the contact would pull;
//   kSandwich:   eq. 3-7, the exact model: Ts = ks (delta - theta_b) + cs (delta' - theta_b'),
//                with the backlash angle theta_b a state that moves by eq. 6 inside [-alpha,
//                alpha].

#include <Eigen/Dense>
#include <string>

#include "balancer/model/robot_params.hpp"

namespace balancer {

enum class BacklashModelKind { kNone, kHysteresis, kSandwich };
[[nodiscard]] BacklashModelKind parse_backlash_model(const std::string& name);  ///< throws
[[nodiscard]] const char* to_string(BacklashModelKind kind) noexcept;

struct RobotState {
  double tilt_rad = 0.0;
  double wheel_rad = 0.0;
  double motor_rad = 0.0;
  double tilt_rate_rad_s = 0.0;
  double wheel_rate_rad_s = 0.0;
  double motor_rate_rad_s = 0.0;
  double current_A = 0.0;     ///< per motor
  double backlash_rad = 0.0;  ///< sandwich model's theta_b (eq. 6), motor side
  int contact_side = 0;       ///< hysteresis model: +1/-1 teeth touching, 0 in the gap
};

struct RobotInput {
  double voltage_V = 0.0;       ///< armature voltage of each motor
  double disturbance_Nm = 0.0;  ///< external torque on the body (a push)
  bool coast = false;           ///< bridge released (open circuit): no armature current
};

struct RobotAccelerations {
  double tilt_rad_s2 = 0.0;
  double wheel_rad_s2 = 0.0;
  double motor_rad_s2 = 0.0;
  double gear_torque_Nm = 0.0;  ///< motor side, total of the n drives
};

/// The teeth meeting within a step (from the gap into contact): the gear's wear and noise. The
/// speed is the relative one they meet at, d(delta)/dt just before, motor side: the hysteresis
/// model's plastic impact takes it all out; on the sandwich model the shaft absorbs it. On the
/// sandwich model every return of theta_b to a wall counts, however soon after it left one.
struct GearContact {
  bool happened = false;
  double speed_rad_s = 0.0;  ///< >= 0
};

class RobotModel {
 public:
  /// Throws std::invalid_argument naming the parameter that makes the model ill-posed.
  RobotModel(const RobotParams& p, BacklashModelKind kind);

  /// Advance by h seconds (RK4; contact events located by bisection). Realtime-safe.
  GearContact step(RobotState& s, const RobotInput& u, double h) const noexcept;
  /// Accelerations and gear torque in the state's current contact phase. Realtime-safe.
  [[nodiscard]] RobotAccelerations accelerations(const RobotState& s,
                                                 const RobotInput& u) const noexcept;
  /// Gear deflection delta, motor side.
  [[nodiscard]] double gear_deflection_rad(const RobotState& s) const noexcept;
  /// Kinetic + potential + shaft spring + magnetic energy (J), zero upright at rest.
  [[nodiscard]] double energy_J(const RobotState& s) const noexcept;
  /// An upright state at rest with the gear in the middle of its gap (or rigid).
  [[nodiscard]] RobotState rest_state(double tilt_rad) const noexcept;

  [[nodiscard]] const RobotParams& params() const noexcept { return p_; }
  [[nodiscard]] BacklashModelKind kind() const noexcept { return kind_; }

  using Vector8 = Eigen::Matrix<double, 8, 1>;

 private:
  enum class Phase { kFree, kRigid, kSandwich };
  struct Derivative {
    Vector8 dy;
    double gear_torque_Nm;
  };
  [[nodiscard]] Derivative evaluate(const Vector8& y, const RobotInput& u, Phase ph) const noexcept;
  [[nodiscard]] Vector8 rk4(const Vector8& y, const RobotInput& u, double h,
                            Phase ph) const noexcept;
  [[nodiscard]] Eigen::Matrix3d mass_matrix(double tilt_rad) const noexcept;
  GearContact hysteresis_step(Vector8& y, int& side, const RobotInput& u, double h) const noexcept;
  void impact(Vector8& y) const noexcept;
  void hold_contact(Vector8& y, double deflection_rad) const noexcept;
  [[nodiscard]] Phase phase_of(const RobotState& s) const noexcept;

  RobotParams p_;
  BacklashModelKind kind_;
  double alpha_;       // half gap, motor side
  double ks_;          // shaft stiffness, motor side, n drives
  double cs_;          // shaft damping, motor side, n drives
  Eigen::Vector3d G_;  // d(delta)/dq
  // Set-up's products, as evaluate() and mass_matrix() once computed them every call: M(0,0),
  // M(1,1), the rotors' M(0,2) = M(2,2), M(0,1) = m r l cos(tilt); m g l; n Kt; n b; ks / cs.
  double m00_ = 0.0, m11_ = 0.0, ir_ = 0.0, coupling_per_cos_ = 0.0;
  double mgl_ = 0.0, n_kt_ = 0.0, n_friction_ = 0.0, ks_over_cs_ = 0.0;
};

}  // namespace balancer
