// The ball-screw table: its steady speed is the one the motor and friction equations give, the
// table does not move before the nut has crossed the gap, and the file's derived values are the
// geometry's.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>

#include "balancer/config/ball_screw_file.hpp"
#include "balancer/servo/ball_screw.hpp"

namespace balancer {
namespace {

BallScrewParams shipped() {
  return load_ball_screw(BALANCER_CONFIG_DIR "/ball-screw.yaml");
}

TEST(BallScrew, DerivedValuesAreTheGeometrys) {
  const BallScrewParams p = shipped();
  const double area = std::numbers::pi * 0.016 * 0.016 / 4.0;
  EXPECT_NEAR(p.axial_stiffness_N_per_m, 2.1e11 * area / 0.5, 1.0);
  EXPECT_NEAR(p.screw_inertia_kgm2, 0.5 * (7850.0 * area * 0.5) * 0.008 * 0.008, 1e-12);
  EXPECT_DOUBLE_EQ(p.backlash_m, 20e-6);
}

TEST(BallScrew, SteadySpeedUnderAConstantVoltage) {
  BallScrewParams p = shipped();
  p.encoder_resolution_m = 0.0;
  BallScrewTable t(p);
  const double volts = 6.0;
  for (int k = 0; k < 2000; ++k) t.step(volts, 0.0);  // 2 s: many mechanical time constants
  const double x0 = t.output();
  for (int k = 0; k < 100; ++k) t.step(volts, 0.0);
  const double v = (t.output() - x0) / (100 * p.period_s);
  // Kt i = b_m w + r F, F = b_t r w, V = R i + Ke w  =>  w = V / (R (b_m + b_t r^2) / Kt + Ke).
  const double r = p.lead_m / (2.0 * std::numbers::pi);
  const double w = volts / (p.resistance_ohm *
                                (p.motor_viscous_Nm_s_per_rad + p.table_viscous_N_s_per_m * r * r) /
                                p.torque_constant_Nm_per_A +
                            p.back_emf_V_s_per_rad);
  EXPECT_NEAR(v, r * w, 1e-4 * r * w);
  EXPECT_TRUE(t.in_contact());
}

TEST(BallScrew, TheTableWaitsUntilTheNutHasCrossedTheGap) {
  BallScrewParams p = shipped();
  p.encoder_resolution_m = 0.0;
  BallScrewTable t(p);  // at rest, the nut in the middle of the gap
  double nut_when_table_moved = -1.0;
  for (int k = 0; k < 200 && nut_when_table_moved < 0.0; ++k) {
    EXPECT_EQ(t.output(), 0.0) << "the table moved before contact, step " << k;
    t.step(0.5, 0.0);
    if (t.output() != 0.0) nut_when_table_moved = t.nut_m();
  }
  ASSERT_GT(nut_when_table_moved, 0.0) << "the table never moved";
  EXPECT_GE(nut_when_table_moved, p.backlash_m / 2.0);
  // On a reversal the nut leaves the flank: nothing pulls the table back (it coasts forward)
  // until the nut reaches the other flank; then the table follows backwards.
  for (int k = 0; k < 300; ++k) t.step(0.5, 0.0);
  double last = t.output();
  int crossing = 0;
  for (; crossing < 3000 && t.nut_m() > t.output() - p.backlash_m / 2.0; ++crossing) {
    t.step(-0.5, 0.0);
    EXPECT_GE(t.output(), last - 1e-15) << "the table was pulled back, step " << crossing;
    last = t.output();
  }
  ASSERT_LT(crossing, 3000) << "the nut never reached the other flank";
  EXPECT_GT(crossing, 1) << "crossing the gap takes time";
  for (int k = 0; k < 200; ++k) t.step(-0.5, 0.0);
  EXPECT_LT(t.output(), last) << "in contact again, the table follows the nut back";
}

TEST(BallScrew, TheScaleQuantisesAndBadParametersAreNamed) {
  BallScrewParams p = shipped();
  BallScrewTable t(p);
  for (int k = 0; k < 50; ++k) t.step(2.0, 0.0);
  const double m = t.measure();
  EXPECT_NEAR(std::fmod(m / p.encoder_resolution_m, 1.0), 0.0, 1e-6);
  EXPECT_LE(m, t.output());
  EXPECT_GT(m, t.output() - p.encoder_resolution_m);
  p.table_mass_kg = 0.0;
  try {
    BallScrewTable bad(p);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("table_mass_kg"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace balancer
