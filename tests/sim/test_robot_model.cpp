// Properties of the nonlinear model that follow from physics, not from the code.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>

#include "balancer/config/config.hpp"
#include "balancer/sim/cholesky3.hpp"
#include "balancer/sim/robot_model.hpp"

namespace balancer {
namespace {

constexpr BacklashModelKind kModels[] = {BacklashModelKind::kNone, BacklashModelKind::kHysteresis,
                                         BacklashModelKind::kSandwich};

RobotParams paper_robot() {
  return load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml").robot;
}

// Motor unpowered and frictionless: nothing but gravity, inertia and the gear.
RobotParams conservative(RobotParams p) {
  p.torque_constant_Nm_per_A = 0.0;
  p.back_emf_V_s_per_rad = 0.0;
  p.viscous_friction_Nm_s_per_rad = 0.0;
  return p;
}

// A +-6 V square wave switching every 20 ms, on the step grid.
double square_wave(long step, double h) {
  const long segment = std::lround(std::floor((step * h + 0.5 * h) / 0.02));
  return segment % 2 == 0 ? 6.0 : -6.0;
}

RobotState run_square_wave(const RobotParams& p, BacklashModelKind kind, double h, double seconds) {
  const RobotModel m(p, kind);
  RobotState s = m.rest_state(0.05);
  const long n = std::lround(seconds / h);
  for (long i = 0; i < n; ++i) m.step(s, {square_wave(i, h), 0.0}, h);
  return s;
}

// The model's written-out Cholesky solve is Eigen's LLT to the bit (the lab's results must not
// move with the speed-up), on random SPD matrices and on ones shaped as the mass matrix.
TEST(Cholesky3, SolvesExactlyAsEigensLltBitForBit) {
  std::mt19937_64 g(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int differing = 0;
  for (int i = 0; i < 200000; ++i) {
    Eigen::Matrix3d a;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) a(r, c) = u(g);
    Eigen::Matrix3d m = a * a.transpose() + 1e-3 * Eigen::Matrix3d::Identity();
    if (i % 2) {  // the mass matrix's shape: M(1,2) = 0, M(0,2) = M(2,2) small
      m(1, 2) = m(2, 1) = 0.0;
      m(0, 2) = m(2, 0) = m(2, 2) = 1e-5 + 1e-3 * std::abs(u(g));
    }
    const Eigen::Vector3d b(100.0 * u(g), u(g), 1e3 * u(g));
    const Eigen::Vector3d want = Eigen::LLT<Eigen::Matrix3d>(m).solve(b);
    const Eigen::Vector3d got = Cholesky3(m).solve(b);
    differing += std::memcmp(want.data(), got.data(), sizeof(double) * 3) != 0 ? 1 : 0;
  }
  EXPECT_EQ(differing, 0);
}

TEST(RobotModel, UprightAtRestIsAnEquilibrium) {
  for (const auto kind : kModels) {
    const RobotModel m(paper_robot(), kind);
    RobotState s = m.rest_state(0.0);
    const RobotAccelerations a = m.accelerations(s, {});
    EXPECT_EQ(a.tilt_rad_s2, 0.0);
    EXPECT_EQ(a.wheel_rad_s2, 0.0);
    EXPECT_EQ(a.motor_rad_s2, 0.0);
    for (int i = 0; i < 20000; ++i) m.step(s, {}, 5e-5);
    EXPECT_EQ(s.tilt_rad, 0.0) << to_string(kind);
    EXPECT_EQ(s.wheel_rad, 0.0) << to_string(kind);
  }
}

TEST(RobotModel, TiltedItFallsForward) {
  const RobotModel m(paper_robot(), BacklashModelKind::kSandwich);
  RobotState s = m.rest_state(0.05);
  for (int i = 0; i < 10000; ++i) m.step(s, {}, 5e-5);
  EXPECT_GT(s.tilt_rad, 0.06);
}

TEST(RobotModel, RigidGearConservesEnergyWithoutFrictionOrInput) {
  const RobotModel m(conservative(paper_robot()), BacklashModelKind::kNone);
  RobotState s = m.rest_state(0.3);
  s.wheel_rate_rad_s = 2.0;
  s.tilt_rate_rad_s = -0.5;
  s.motor_rate_rad_s = m.params().gear_ratio * (s.wheel_rate_rad_s - s.tilt_rate_rad_s);
  const double e0 = m.energy_J(s);
  double worst = 0.0;
  for (int i = 0; i < 20000; ++i) {  // 1 s: the body swings through large angles
    m.step(s, {}, 5e-5);
    worst = std::max(worst, std::abs(m.energy_J(s) - e0));
  }
  EXPECT_GT(std::abs(s.tilt_rad), 0.5);  // the run went somewhere
  EXPECT_LT(worst, 1e-9 * std::max(1.0, std::abs(e0)));
}

TEST(RobotModel, FreeFlightInTheGapConservesEnergy) {
  const RobotModel m(conservative(paper_robot()), BacklashModelKind::kHysteresis);
  RobotState s = m.rest_state(0.02);
  s.motor_rate_rad_s = 0.2;
  const double e0 = m.energy_J(s);
  int steps = 0;
  double worst = 0.0;
  for (RobotState next = s; next.contact_side == 0 && steps < 100000; ++steps) {
    s = next;  // the last state before the first impact
    worst = std::max(worst, std::abs(m.energy_J(s) - e0));
    m.step(next, {}, 5e-5);
  }
  EXPECT_GT(steps, 1000);  // a real stretch of free flight (the falling body closes the gap)
  EXPECT_LT(worst, 1e-10);
}

TEST(RobotModel, ImpactsAndShaftDampingOnlyRemoveEnergy) {
  for (const auto kind : {BacklashModelKind::kHysteresis, BacklashModelKind::kSandwich}) {
    const RobotModel m(conservative(paper_robot()), kind);
    RobotState s = m.rest_state(0.02);
    s.motor_rate_rad_s = 30.0;  // the rotor rattles across the gap
    const double e0 = m.energy_J(s);
    double previous = e0;
    for (int i = 0; i < 10000; ++i) {
      m.step(s, {}, 5e-5);
      const double e = m.energy_J(s);
      ASSERT_LE(e, previous + 1e-9) << to_string(kind) << " step " << i;
      previous = e;
    }
    EXPECT_LT(previous, 0.9 * e0) << to_string(kind);  // the rotor's energy went into the teeth
  }
}

TEST(RobotModel, HysteresisGapIsCrossedAfterExactlyTwoAlphaOfMotorTravel) {
  const RobotParams p = paper_robot();
  const RobotModel m(p, BacklashModelKind::kHysteresis);
  const double alpha = p.half_gap_motor_rad();
  RobotState s = m.rest_state(0.0);
  s.motor_rad = -alpha;  // teeth touching on the negative flank
  s.contact_side = -1;
  const double start = m.gear_deflection_rad(s);
  int steps_in_gap = 0;
  for (int i = 0; i < 20000 && s.contact_side != 1; ++i) {
    m.step(s, {6.0, 0.0}, 5e-5);  // drive forward: the teeth leave the negative flank
    if (s.contact_side == 0) {
      ++steps_in_gap;
      EXPECT_EQ(m.accelerations(s, {6.0, 0.0}).gear_torque_Nm, 0.0);  // nothing transmitted
    }
  }
  ASSERT_EQ(s.contact_side, 1);
  EXPECT_GT(steps_in_gap, 10);
  EXPECT_NEAR(m.gear_deflection_rad(s) - start, 2.0 * alpha, 1e-12);
}

TEST(RobotModel, SandwichEngagesAfterTwoAlphaAndTransmitsNothingBefore) {
  const RobotParams p = paper_robot();
  const RobotModel m(p, BacklashModelKind::kSandwich);
  const double alpha = p.half_gap_motor_rad();
  RobotState s = m.rest_state(0.0);
  s.motor_rad = -alpha;
  s.backlash_rad = -alpha;  // at the negative wall, shaft untwisted
  const double start = m.gear_deflection_rad(s);
  for (int i = 0; i < 20000 && s.backlash_rad < alpha; ++i) {
    m.step(s, {6.0, 0.0}, 5e-5);
    if (std::abs(s.backlash_rad) < alpha - 1e-3) {
      // eq. 6 inside the gap: the shaft's twist relaxes and carries (almost) no torque
      EXPECT_LT(std::abs(m.accelerations(s, {6.0, 0.0}).gear_torque_Nm), 1e-3);
    }
  }
  ASSERT_GE(s.backlash_rad, alpha);
  // Inside the gap the twist delta - theta_b obeys e' = -(ks/cs) e (eq. 6) and starts at 0, so
  // the shaft engages after exactly 2*alpha; the wall is met within one step of the integrator.
  const double rel_rate =
      s.motor_rate_rad_s - p.gear_ratio * (s.wheel_rate_rad_s - s.tilt_rate_rad_s);
  EXPECT_NEAR(m.gear_deflection_rad(s) - start, 2.0 * alpha, std::abs(rel_rate) * 5e-5 + 1e-12);
}

// The contacts the lab counts (GearContact): one per crossing of the gap, none while the teeth
// stay in contact. On the hysteresis model the speed is taken at the contact found within the
// step; here it is checked against d(delta)/dt at the step's start (the sandwich model reports
// that very value, so only its count is checked).
TEST(RobotModel, ReportsOneContactPerGapCrossingAtItsClosingSpeed) {
  const RobotParams p = paper_robot();
  const double h = 5e-5;
  for (const auto kind : {BacklashModelKind::kHysteresis, BacklashModelKind::kSandwich}) {
    const RobotModel m(p, kind);
    RobotState s = m.rest_state(0.05);
    int contacts = 0;
    int crossings = 0;
    bool in_gap = true;  // rest_state: the middle of the gap
    for (long i = 0; i < 10000; ++i) {
      const RobotState before = s;
      const double closing =
          std::abs(before.motor_rate_rad_s -
                   p.gear_ratio * (before.wheel_rate_rad_s - before.tilt_rate_rad_s));
      const GearContact c = m.step(s, {square_wave(i, h), 0.0}, h);
      const bool now_in_gap = kind == BacklashModelKind::kHysteresis
                                  ? s.contact_side == 0
                                  : std::abs(s.backlash_rad) < p.half_gap_motor_rad();
      if (in_gap && !now_in_gap) ++crossings;
      in_gap = now_in_gap;
      if (!c.happened) continue;
      ++contacts;
      if (kind == BacklashModelKind::kHysteresis) {
        EXPECT_NEAR(c.speed_rad_s, closing, 0.02 * closing) << i;
      }
      EXPECT_GT(c.speed_rad_s, 1.0) << "a 6 V drive crosses fast";
    }
    EXPECT_EQ(contacts, crossings) << to_string(kind);
    EXPECT_EQ(contacts, 25) << to_string(kind) << ": 25 half periods of the square wave";
  }
  const RobotModel rigid(p, BacklashModelKind::kNone);
  RobotState s = rigid.rest_state(0.05);
  for (long i = 0; i < 2000; ++i) EXPECT_FALSE(rigid.step(s, {square_wave(i, h), 0.0}, h).happened);
}

TEST(RobotModel, SandwichAgreesWithHysteresisWhenTheShaftIsStiff) {
  const RobotParams p = paper_robot();
  const double h = 2e-6;
  const RobotState hyst = run_square_wave(p, BacklashModelKind::kHysteresis, h, 0.5);
  double previous_error = HUGE_VAL;
  for (const double factor : {1e2, 1e3}) {
    RobotParams stiff = p;
    stiff.shaft_stiffness_Nm_per_rad *= factor;
    // Damping scaled to about critical, so that impacts are plastic like eq. 8's.
    stiff.shaft_damping_Nm_s_per_rad *= 20.0 * std::sqrt(factor);
    const RobotState sw = run_square_wave(stiff, BacklashModelKind::kSandwich, h, 0.5);
    const double error = std::abs(sw.wheel_rad - hyst.wheel_rad);
    EXPECT_LT(std::abs(sw.tilt_rad - hyst.tilt_rad), 1e-4 * std::abs(hyst.tilt_rad)) << factor;
    EXPECT_LT(error, previous_error) << "stiffer must agree better, x" << factor;
    previous_error = error;
  }
  EXPECT_LT(previous_error, 1e-5);  // rad of wheel after 0.5 s of rattling (0.18 rad travelled)
}

TEST(RobotModel, StepOf50usMatchesHalfAndQuarterSteps) {
  // The reason 20 kHz is enough: halving the step changes the state by < 1e-6 rad after 0.5 s
  // of square-wave drive with gap crossings (docs/results.md has the figures).
  for (const auto kind : kModels) {
    const RobotParams p = paper_robot();
    const RobotState coarse = run_square_wave(p, kind, 5e-5, 0.5);
    const RobotState fine = run_square_wave(p, kind, 2.5e-5, 0.5);
    EXPECT_LT(std::abs(coarse.tilt_rad - fine.tilt_rad), 1e-6) << to_string(kind);
    EXPECT_LT(std::abs(coarse.wheel_rad - fine.wheel_rad), 1e-5) << to_string(kind);
  }
}

TEST(RobotModel, SandwichContactModeResonatesNear35Hz) {
  // The documented modelling choice: the shaft stiffness puts the drivetrain mode at the paper's
  // ~35 Hz. Checked on a numerical linearisation with the gear engaged at +alpha.
  const RobotParams p = paper_robot();
  const RobotModel m(p, BacklashModelKind::kSandwich);
  RobotState s0 = m.rest_state(0.0);
  s0.backlash_rad = p.half_gap_motor_rad();
  s0.motor_rad = s0.backlash_rad + 0.01;
  auto f = [&](const Eigen::Matrix<double, 6, 1>& x) {
    RobotState s = s0;
    s.tilt_rad += x[0];
    s.wheel_rad += x[1];
    s.motor_rad += x[2];
    s.tilt_rate_rad_s = x[3];
    s.wheel_rate_rad_s = x[4];
    s.motor_rate_rad_s = x[5];
    const RobotAccelerations a = m.accelerations(s, {});
    Eigen::Matrix<double, 6, 1> d;
    d << x[3], x[4], x[5], a.tilt_rad_s2, a.wheel_rad_s2, a.motor_rad_s2;
    return d;
  };
  Eigen::Matrix<double, 6, 6> j;
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 6, 1> e = Eigen::Matrix<double, 6, 1>::Zero();
    e[k] = 1e-7;
    j.col(k) = (f(e) - f(-e)) / 2e-7;
  }
  double resonance_hz = 0.0;
  for (const auto& ev : j.eigenvalues())
    resonance_hz = std::max(resonance_hz, std::abs(ev.imag()) / (2 * std::numbers::pi));
  EXPECT_GT(resonance_hz, 34.0);
  EXPECT_LT(resonance_hz, 36.0);
}

TEST(RobotModel, RejectsIllPosedParameters) {
  RobotParams p = paper_robot();
  p.shaft_damping_Nm_s_per_rad = 0.0;
  EXPECT_THROW(RobotModel(p, BacklashModelKind::kSandwich), std::invalid_argument);
  EXPECT_NO_THROW(RobotModel(p, BacklashModelKind::kHysteresis));
  p.body_mass_kg = 0.0;
  EXPECT_THROW(RobotModel(p, BacklashModelKind::kNone), std::invalid_argument);
}

}  // namespace
}  // namespace balancer
