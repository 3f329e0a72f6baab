// Each control law on inputs whose outputs are worked out by hand.
#include <gtest/gtest.h>

#include <cmath>

#include "balancer/control/lqr.hpp"
#include "balancer/control/pid.hpp"
#include "balancer/control/switching.hpp"

namespace balancer {
namespace {

ControlInput state(double tilt, double rate, double wheel, double wheel_rate) {
  ControlInput in;
  in.tilt_rad = tilt;
  in.tilt_rate_rad_s = rate;
  in.wheel_rad = wheel;
  in.wheel_rate_rad_s = wheel_rate;
  return in;
}

TEST(Lqr, IsMinusKxAndLimited) {
  const LqrController lqr(GainRow(1.0, 2.0, 3.0, 4.0), 12.0);
  // -(0.1*1 - 0.2*2 + 0.3*3 + 0.05*4) = -0.8
  LqrController c = lqr;
  EXPECT_DOUBLE_EQ(c.step(state(0.1, -0.2, 0.3, 0.05)).voltage_V, -0.8);
  EXPECT_DOUBLE_EQ(c.step(state(20.0, 0, 0, 0)).voltage_V, -12.0);
  EXPECT_DOUBLE_EQ(c.step(state(-20.0, 0, 0, 0)).voltage_V, 12.0);
}

TEST(Pid, HandComputedSequence) {
  PidParams p;
  p.kp = 2.0;
  p.ki = 1.0;
  p.kd = 0.5;
  p.derivative_filter_s = 0.05;
  p.output_min = -10.0;
  p.output_max = 10.0;
  p.period_s = 0.1;
  Pid pid(p);
  // D[k] = (Tf D[k-1] + kd (e[k] - e[k-1])) / (Tf + dt); I += dt ki e (no saturation here).
  EXPECT_NEAR(pid.step(1.0), 2.0, 1e-12);                      // P 2, I 0 (then 0.1), D 0 (no kick)
  EXPECT_NEAR(pid.step(1.0), 2.1, 1e-12);                      // P 2, I 0.1, D 0
  EXPECT_NEAR(pid.step(0.5), 1.0 + 0.2 - 0.25 / 0.15, 1e-12);  // D = 0.5*(-0.5)/0.15
  EXPECT_NEAR(pid.step(0.5), 1.0 + 0.25 - 0.05 * (0.25 / 0.15) / 0.15, 1e-12);
}

TEST(Pid, FeedforwardAddsToTheOutput) {
  PidParams p;
  p.kp = 2.0;
  p.output_min = -10.0;
  p.output_max = 10.0;
  Pid pid(p);
  EXPECT_DOUBLE_EQ(pid.step(1.0, 3.0), 5.0);
}

TEST(Pid, AntiWindupKeepsTheIntegratorBoundedAndLeavesSaturationAtOnce) {
  PidParams p;
  p.kp = 1.0;
  p.ki = 10.0;
  p.output_min = -1.0;
  p.output_max = 1.0;
  p.period_s = 0.01;
  Pid pid(p);
  for (int k = 0; k < 200; ++k) EXPECT_DOUBLE_EQ(pid.step(5.0), 1.0);
  // Back-calculation with Tt = Ti = 0.1 s: I converges to the fixed point of
  // ki e + (1 - (e + I))/Tt = 0, i.e. I = 1 for e = 5. A plain integrator would hold 100.
  EXPECT_NEAR(pid.integral(), 1.0, 1e-6);
  const double after = pid.step(-0.1);
  EXPECT_LT(after, 1.0);
  EXPECT_NEAR(after, -0.1 + 1.0, 1e-6);
}

TEST(Pid, RejectsInconsistentParameters) {
  PidParams p;
  p.output_min = 1.0;
  p.output_max = -1.0;
  EXPECT_THROW(Pid{p}, std::invalid_argument);
  p.output_max = 2.0;
  p.period_s = 0.0;
  EXPECT_THROW(Pid{p}, std::invalid_argument);
}

TEST(BacklashController, GainIsUmaxOverThetaBmax) {
  const BacklashController b(12.0, 0.366);  // eq. 10
  EXPECT_DOUBLE_EQ(b.gain_V_per_rad(), 12.0 / 0.366);
  EXPECT_DOUBLE_EQ(b.voltage(0.366), 12.0);  // full gap ahead: full voltage (eq. 9)
  EXPECT_DOUBLE_EQ(b.voltage(-0.183), -6.0);
  EXPECT_DOUBLE_EQ(b.voltage(0.0), 0.0);
}

TEST(TiltWeighting, FullBelowHbZeroAboveMbContinuousBetween) {
  const TiltWeighting w(0.17, 0.6);
  EXPECT_DOUBLE_EQ(w.weight(0.0), 1.0);
  EXPECT_DOUBLE_EQ(w.weight(0.17), 1.0);
  EXPECT_DOUBLE_EQ(w.weight(-0.17), 1.0);
  EXPECT_DOUBLE_EQ(w.weight(0.6), 0.0);
  EXPECT_DOUBLE_EQ(w.weight(-0.9), 0.0);
  EXPECT_NEAR(w.weight(0.385), 0.5, 1e-12);  // midway
  // Continuity: no jump anywhere on a fine grid (slope 1/(Mb - Hb) = 2.33 per rad).
  double previous = w.weight(-1.0);
  for (double t = -1.0; t <= 1.0; t += 1e-4) {
    const double now = w.weight(t);
    EXPECT_LE(std::abs(now - previous), 1e-4 / (0.6 - 0.17) + 1e-12) << t;
    previous = now;
  }
  EXPECT_THROW(TiltWeighting(0.6, 0.17), std::invalid_argument);
}

TEST(Switching, LqrInContactBacklashLawInBacklashMode) {
  const LqrController lqr(GainRow(-400.0, -150.0, -6.0, -7.0), 12.0);
  const BacklashController bl(12.0, 0.366);
  SwitchingController s(lqr, bl, 12.0);
  ControlInput in = state(0.01, 0.0, 0.0, 0.0);
  EXPECT_DOUBLE_EQ(s.step(in).voltage_V, 4.0);  // LQR: 400*0.01
  EXPECT_EQ(s.step(in).law, ControlLaw::kLqr);
  in.backlash_mode = true;
  in.backlash_rad = -0.183;
  const ControlOutput out = s.step(in);
  EXPECT_DOUBLE_EQ(out.voltage_V, -6.0);
  EXPECT_EQ(out.law, ControlLaw::kBacklash);
  EXPECT_DOUBLE_EQ(out.backlash_weight, 1.0);
}

TEST(Switching, WeightedBlendsByTilt) {
  const LqrController lqr(GainRow(-10.0, 0.0, 0.0, 0.0), 12.0);
  const BacklashController bl(12.0, 0.366);
  SwitchingController s(lqr, bl, TiltWeighting(0.17, 0.6), 12.0);
  ControlInput in = state(0.385, 0.0, 0.0, 0.0);  // w = 0.5, LQR 3.85 V
  in.backlash_mode = true;
  in.backlash_rad = 0.183;  // backlash law 6 V
  const ControlOutput mid = s.step(in);
  EXPECT_NEAR(mid.voltage_V, 0.5 * 6.0 + 0.5 * 3.85, 1e-12);
  EXPECT_EQ(mid.law, ControlLaw::kBlended);
  in.tilt_rad = 0.7;  // above Mb: LQR alone, 7 V
  EXPECT_NEAR(s.step(in).voltage_V, 7.0, 1e-12);
  EXPECT_EQ(s.step(in).law, ControlLaw::kLqr);
  in.tilt_rad = 0.1;  // below Hb: backlash law alone
  EXPECT_NEAR(s.step(in).voltage_V, 6.0, 1e-12);
}

}  // namespace
}  // namespace balancer

namespace balancer {
namespace {

TEST(Pid, SetpointWeightsMoveOnlyTheSetpointPath) {
  PidParams p;
  p.kp = 2.0;
  p.ki = 0.5;
  p.kd = 0.3;
  p.derivative_filter_s = 0.01;
  p.output_min = -100.0;
  p.output_max = 100.0;
  p.period_s = 0.01;
  Pid error_form(p), weighted(p);
  // b = c = 1 is the error form, sample for sample.
  for (int k = 0; k < 50; ++k) {
    const double r = k < 10 ? 0.0 : 1.0, y = 0.02 * k;
    EXPECT_DOUBLE_EQ(weighted.step_weighted(r, y), error_form.step(r - y)) << k;
  }
  // b = c = 0 (seed eq. 4): a setpoint step moves only the integrator; a change of the
  // measurement is answered as by the error form.
  p.setpoint_weight_p = 0.0;
  p.setpoint_weight_d = 0.0;
  Pid eq4(p);
  EXPECT_DOUBLE_EQ(eq4.step_weighted(0.0, 0.0), 0.0);
  EXPECT_NEAR(eq4.step_weighted(1.0, 0.0), 0.0, 1e-15) << "the first sample after the step: "
                                                          "no P, no D kick, integral not yet";
  EXPECT_NEAR(eq4.step_weighted(1.0, 0.0), p.ki * p.period_s * 1.0, 1e-15);
  Pid a(p), b(p);
  (void)a.step_weighted(0.0, 0.0);
  (void)b.step(0.0);
  EXPECT_DOUBLE_EQ(a.step_weighted(0.0, 0.1), b.step(-0.1)) << "with r = 0 both forms agree";
}

}  // namespace
}  // namespace balancer
