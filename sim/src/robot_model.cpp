#include "balancer/sim/robot_model.hpp"

#include "balancer/sim/cholesky3.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace balancer {
namespace {

using Vector8 = RobotModel::Vector8;

RobotState unpack(const Vector8& y, const RobotState& like) {
  RobotState s = like;
  s.tilt_rad = y[0];
  s.wheel_rad = y[1];
  s.motor_rad = y[2];
  s.tilt_rate_rad_s = y[3];
  s.wheel_rate_rad_s = y[4];
  s.motor_rate_rad_s = y[5];
  s.current_A = y[6];
  s.backlash_rad = y[7];
  return s;
}

Vector8 pack(const RobotState& s) {
  Vector8 y;
  y << s.tilt_rad, s.wheel_rad, s.motor_rad, s.tilt_rate_rad_s, s.wheel_rate_rad_s,
      s.motor_rate_rad_s, s.current_A, s.backlash_rad;
  return y;
}

void require_positive(double v, const char* name) {
  if (!(v > 0.0)) throw std::invalid_argument(std::string("robot model: ") + name + " must be > 0");
}

}  // namespace

RobotModel::RobotModel(const RobotParams& p, BacklashModelKind kind) : p_(p), kind_(kind) {
  require_positive(p.body_mass_kg, "body mass");
  require_positive(p.wheel_radius_m, "wheel radius");
  require_positive(p.rotor_inertia_at_wheel_kgm2, "rotor inertia (Jm)");
  require_positive(p.gear_ratio, "gear ratio");
  require_positive(p.armature_resistance_ohm, "armature resistance");
  if (p.motor_count < 1) throw std::invalid_argument("robot model: motor count must be >= 1");
  if (p.body_inertia_kgm2 < 0.0 || p.wheel_inertia_kgm2 < 0.0 || p.armature_inductance_H < 0.0 ||
      p.viscous_friction_Nm_s_per_rad < 0.0) {
    throw std::invalid_argument("robot model: inertias, inductance and friction must be >= 0");
  }
  alpha_ = kind == BacklashModelKind::kNone ? 0.0 : p.half_gap_motor_rad();
  if (kind != BacklashModelKind::kNone) require_positive(p.backlash_gap_motor_rad, "backlash gap");
  const double to_motor = p.motor_count / (p.gear_ratio * p.gear_ratio);
  ks_ = p.shaft_stiffness_Nm_per_rad * to_motor;
  cs_ = p.shaft_damping_Nm_s_per_rad * to_motor;
  if (kind == BacklashModelKind::kSandwich) {
    require_positive(p.shaft_stiffness_Nm_per_rad, "shaft stiffness (sandwich model)");
    require_positive(p.shaft_damping_Nm_s_per_rad,
                     "shaft damping (sandwich model, eq. 6 divides by it)");
  }
  G_ << p.gear_ratio, -p.gear_ratio, 1.0;
  // The mass matrix's constant entries, computed as mass_matrix() once computed them every call.
  const double n = p_.motor_count;
  const double r = p_.wheel_radius_m;
  ir_ = n * p_.rotor_inertia_kgm2();
  m00_ = p_.body_mass_kg * p_.com_height_m * p_.com_height_m + p_.body_inertia_kgm2 + ir_;
  m11_ = (n * p_.wheel_mass_kg + p_.body_mass_kg) * r * r + n * p_.wheel_inertia_kgm2;
  coupling_per_cos_ = p_.body_mass_kg * r * p_.com_height_m;
  mgl_ = p_.body_mass_kg * p_.gravity_mps2 * p_.com_height_m;
  n_kt_ = n * p_.torque_constant_Nm_per_A;
  n_friction_ = n * p_.viscous_friction_Nm_s_per_rad;
  ks_over_cs_ = cs_ > 0.0 ? ks_ / cs_ : 0.0;  // the sandwich model alone uses it
}

Eigen::Matrix3d RobotModel::mass_matrix(double tilt) const noexcept {
  const double coupling = coupling_per_cos_ * std::cos(tilt);
  Eigen::Matrix3d m;
  m(0, 0) = m00_;
  m(1, 0) = m(0, 1) = coupling;
  m(2, 0) = m(0, 2) = ir_;
  m(1, 1) = m11_;
  m(2, 1) = m(1, 2) = 0.0;
  m(2, 2) = ir_;
  return m;
}

RobotModel::Derivative RobotModel::evaluate(const Vector8& y, const RobotInput& u,
                                            Phase ph) const noexcept {
  const double tilt = y[0];
  const Eigen::Vector3d qd = y.segment<3>(3);
  const double motor_rate = qd[2];

  double current = y[6];
  double current_rate = 0.0;
  if (u.coast) {
    current = 0.0;  // released bridge: the (small) stored current is taken as gone at once
  } else if (p_.armature_inductance_H > 0.0) {
    current_rate = (u.voltage_V - p_.armature_resistance_ohm * current -
                    p_.back_emf_V_s_per_rad * motor_rate) /
                   p_.armature_inductance_H;
  } else {
    current = (u.voltage_V - p_.back_emf_V_s_per_rad * motor_rate) / p_.armature_resistance_ohm;
  }

  // Right-hand side of M q'' = f (the velocity terms of d/dt dT/dq' - dT/dq moved over).
  Eigen::Vector3d f;
  const double sin_tilt = std::sin(tilt);
  f[0] = mgl_ * sin_tilt + u.disturbance_Nm;
  f[1] = coupling_per_cos_ * sin_tilt * qd[0] * qd[0];
  f[2] = n_kt_ * current - n_friction_ * motor_rate;

  const Cholesky3 m(mass_matrix(tilt));
  Eigen::Vector3d qdd = Eigen::Vector3d::Zero();
  double gear_torque = 0.0;
  double backlash_rate = 0.0;
  switch (ph) {
    case Phase::kFree:
      qdd = m.solve(f);
      break;
    case Phase::kRigid: {
      // Constraint G q'' = 0 (G is constant): Tg = G M^-1 f / (G M^-1 G).
      const Eigen::Vector3d minv_f = m.solve(f);
      const Eigen::Vector3d minv_g = m.solve(G_);
      gear_torque = G_.dot(minv_f) / G_.dot(minv_g);
      qdd = minv_f - minv_g * gear_torque;
      break;
    }
    case Phase::kSandwich: {
      const double delta = y[2] - p_.gear_ratio * (y[1] - y[0]);
      const double delta_rate = G_.dot(qd);
      const double theta_b = y[7];
      // eq. 6: inside the gap theta_b follows so that the shaft carries no torque; at a wall it
      // may only move back into the gap.
      const double free_rate = delta_rate + ks_over_cs_ * (delta - theta_b);
      if (theta_b >= alpha_) {
        backlash_rate = std::min(0.0, free_rate);
      } else if (theta_b <= -alpha_) {
        backlash_rate = std::max(0.0, free_rate);
      } else {
        backlash_rate = free_rate;
      }
      gear_torque = ks_ * (delta - theta_b) + cs_ * (delta_rate - backlash_rate);  // eq. 3-5
      qdd = m.solve(f - G_ * gear_torque);
      break;
    }
  }
  Derivative d;
  for (int i = 0; i < 3; ++i) {
    d.dy[i] = qd[i];
    d.dy[3 + i] = qdd[i];
  }
  d.dy[6] = current_rate;
  d.dy[7] = backlash_rate;
  d.gear_torque_Nm = gear_torque;
  return d;
}

RobotModel::Vector8 RobotModel::rk4(const Vector8& y, const RobotInput& u, double h,
                                    Phase ph) const noexcept {
  const Vector8 k1 = evaluate(y, u, ph).dy;
  const Vector8 k2 = evaluate(y + 0.5 * h * k1, u, ph).dy;
  const Vector8 k3 = evaluate(y + 0.5 * h * k2, u, ph).dy;
  const Vector8 k4 = evaluate(y + h * k3, u, ph).dy;
  return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

double RobotModel::gear_deflection_rad(const RobotState& s) const noexcept {
  return s.motor_rad - p_.gear_ratio * (s.wheel_rad - s.tilt_rad);
}

void RobotModel::hold_contact(Vector8& y, double deflection) const noexcept {
  // RK4 keeps the linear invariant G q' = 0 to rounding; this removes the rounding drift.
  y[2] = p_.gear_ratio * (y[1] - y[0]) + deflection;
  y[5] = p_.gear_ratio * (y[4] - y[3]);
}

void RobotModel::impact(Vector8& y) const noexcept {
  // Plastic impact of the teeth (eq. 8: the load takes the motor's speed): the impulse along G
  // that makes G q' = 0, q'+ = q'- - M^-1 G (G q'-) / (G M^-1 G).
  const Cholesky3 m(mass_matrix(y[0]));
  const Eigen::Vector3d minv_g = m.solve(G_);
  const Eigen::Vector3d qd = y.segment<3>(3);
  y.segment<3>(3) = qd - minv_g * (G_.dot(qd) / G_.dot(minv_g));
}

GearContact RobotModel::hysteresis_step(Vector8& y, int& side, const RobotInput& u,
                                        double h) const noexcept {
  if (side != 0 && side * evaluate(y, u, Phase::kRigid).gear_torque_Nm < 0.0) {
    side = 0;  // the contact would have to pull: the teeth separate
  }
  if (side != 0) {
    y = rk4(y, u, h, Phase::kRigid);
    hold_contact(y, side * alpha_);
    return {};
  }
  const Vector8 trial = rk4(y, u, h, Phase::kFree);
  const double d = trial[2] - p_.gear_ratio * (trial[1] - trial[0]);
  if (std::abs(d) <= alpha_) {
    y = trial;
    return {};
  }
  // The gap closes within this step: find when, to 1e-9 of the step, by bisection.
  const int s = d > 0.0 ? 1 : -1;
  double lo = 0.0;
  double hi = h;
  for (int k = 0; k < 30; ++k) {
    const double mid = 0.5 * (lo + hi);
    const Vector8 probe = rk4(y, u, mid, Phase::kFree);
    const double dm = probe[2] - p_.gear_ratio * (probe[1] - probe[0]);
    (s * dm > alpha_ ? hi : lo) = mid;
  }
  Vector8 at = rk4(y, u, hi, Phase::kFree);
  at[2] = p_.gear_ratio * (at[1] - at[0]) + s * alpha_;  // onto the wall (moved < 1e-9 h)
  const GearContact contact{true, std::abs(G_.dot(at.segment<3>(3)))};
  impact(at);  // the speeds: momentum-consistent plastic impulse
  side = s;
  y = rk4(at, u, h - hi, Phase::kRigid);
  hold_contact(y, s * alpha_);
  return contact;
}

GearContact RobotModel::step(RobotState& s, const RobotInput& u, double h) const noexcept {
  Vector8 y = pack(s);
  int side = s.contact_side;
  GearContact contact;
  switch (kind_) {
    case BacklashModelKind::kNone:
      y = rk4(y, u, h, Phase::kRigid);
      hold_contact(y, 0.0);
      break;
    case BacklashModelKind::kSandwich: {
      const bool in_gap = std::abs(y[7]) < alpha_;
      const double approach = std::abs(G_.dot(y.segment<3>(3)));
      y = rk4(y, u, h, Phase::kSandwich);
      y[7] = std::clamp(y[7], -alpha_, alpha_);
      if (in_gap && std::abs(y[7]) >= alpha_) contact = {true, approach};  // theta_b at a wall
      break;
    }
    case BacklashModelKind::kHysteresis:
      contact = hysteresis_step(y, side, u, h);
      break;
  }
  if (u.coast) {
    y[6] = 0.0;
  } else if (!(p_.armature_inductance_H > 0.0)) {
    y[6] = (u.voltage_V - p_.back_emf_V_s_per_rad * y[5]) / p_.armature_resistance_ohm;
  }
  s = unpack(y, s);
  s.contact_side = side;
  return contact;
}

RobotModel::Phase RobotModel::phase_of(const RobotState& s) const noexcept {
  switch (kind_) {
    case BacklashModelKind::kNone:
      return Phase::kRigid;
    case BacklashModelKind::kSandwich:
      return Phase::kSandwich;
    case BacklashModelKind::kHysteresis:
      return s.contact_side != 0 ? Phase::kRigid : Phase::kFree;
  }
  return Phase::kFree;
}

RobotAccelerations RobotModel::accelerations(const RobotState& s,
                                             const RobotInput& u) const noexcept {
  const Derivative d = evaluate(pack(s), u, phase_of(s));
  return {d.dy[3], d.dy[4], d.dy[5], d.gear_torque_Nm};
}

double RobotModel::energy_J(const RobotState& s) const noexcept {
  const Eigen::Vector3d qd(s.tilt_rate_rad_s, s.wheel_rate_rad_s, s.motor_rate_rad_s);
  double e = 0.5 * qd.dot(mass_matrix(s.tilt_rad) * qd);
  e += p_.body_mass_kg * p_.gravity_mps2 * p_.com_height_m * (std::cos(s.tilt_rad) - 1.0);
  if (kind_ == BacklashModelKind::kSandwich) {
    const double twist = gear_deflection_rad(s) - s.backlash_rad;
    e += 0.5 * ks_ * twist * twist;
  }
  e += 0.5 * p_.motor_count * p_.armature_inductance_H * s.current_A * s.current_A;
  return e;
}

RobotState RobotModel::rest_state(double tilt_rad) const noexcept {
  RobotState s;
  s.tilt_rad = tilt_rad;
  s.wheel_rad = tilt_rad;  // motor at 0 relative to the body: delta = 0, the middle of the gap
  s.contact_side = 0;
  return s;
}

BacklashModelKind parse_backlash_model(const std::string& name) {
  if (name == "none") return BacklashModelKind::kNone;
  if (name == "hysteresis") return BacklashModelKind::kHysteresis;
  if (name == "sandwich") return BacklashModelKind::kSandwich;
  throw std::invalid_argument("unknown backlash model '" + name + "' (none, hysteresis, sandwich)");
}

const char* to_string(BacklashModelKind kind) noexcept {
  switch (kind) {
    case BacklashModelKind::kNone:
      return "none";
    case BacklashModelKind::kHysteresis:
      return "hysteresis";
    case BacklashModelKind::kSandwich:
      return "sandwich";
  }
  return "?";
}

}  // namespace balancer
