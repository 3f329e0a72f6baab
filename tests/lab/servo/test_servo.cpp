// The servo loops of the backlash study: step figures of a loop solvable by hand, the relay
// experiment against the exact ultimate point, and the harmonic-balance prediction against the
// simulated loop.
#include <gtest/gtest.h>

#include <cmath>

#include "balancer/servo/servo.hpp"

namespace balancer {
namespace {

TEST(Servo, StepFiguresOfAFirstOrderLoop) {
  // P control k of 1/s: y = 1 - e^{-k t}. Rise (10-90 %) ln 9 / k, settling (2 %) ln 50 / k,
  // no overshoot, IAE 1/k.
  ServoSetup s;
  s.pid = pid_from({2.0, 0.0, 0.0, 0.0, 0.0}, 0.001);
  s.duration_s = 10.0;
  const StepMetrics m = step_metrics(run_servo({{1.0}, {1.0, 0.0}, 0.0}, s), s);
  EXPECT_NEAR(m.rise_time_s, std::log(9.0) / 2.0, 2e-3);
  EXPECT_NEAR(m.settling_time_s, std::log(50.0) / 2.0, 2e-3);
  EXPECT_DOUBLE_EQ(m.overshoot_pct, 0.0);
  EXPECT_NEAR(m.iae, 0.5, 2e-3);
  EXPECT_NEAR(m.steady_state_error, 0.0, 1e-6);
}

TEST(Servo, ALoadStepIsRegulatedAwayByTheIntegrator) {
  ServoSetup s;
  const TransferFunction p2{{1.0}, {1.0, 4.0, 6.0, 4.0, 1.0}, 0.0};
  s.pid = pid_from(ziegler_nichols(ultimate_point(p2)).pid, 0.01);
  s.duration_s = 150.0;
  s.load_time_s = 60.0;
  s.load = 1.0;
  const StepMetrics m = step_metrics(run_servo(p2, s), s);
  EXPECT_GT(m.peak_error_after_load_step, 0.1);
  EXPECT_LT(m.peak_error_after_load_step, 1.0);  // at most the open-loop static deviation
  EXPECT_NEAR(m.steady_state_error, 0.0, 1e-4);  // measured before the load step
}

TEST(Servo, RelayExperimentFindsTheUltimatePoint) {
  const TransferFunction p2{{1.0}, {1.0, 4.0, 6.0, 4.0, 1.0}, 0.0};
  const UltimatePoint u = ultimate_point(p2);
  RelaySetup r;
  const RelayResult clean = relay_experiment(p2, r);
  EXPECT_NEAR(clean.ku, u.ku, 0.03 * u.ku);  // the describing-function approximation
  EXPECT_NEAR(clean.tu_s, u.tu_s, 0.02 * u.tu_s);
  // Backlash at the plant input shrinks the relay's swing by d/2 on each side: a falls, the
  // estimated Ku rises by about h / (h - d/2).
  r.backlash_deadband = 0.2;
  const RelayResult with_backlash = relay_experiment(p2, r);
  EXPECT_NEAR(with_backlash.ku / clean.ku, 1.0 / 0.9, 0.01);
  EXPECT_NEAR(with_backlash.tu_s, clean.tu_s, 1e-6 * clean.tu_s);
}

TEST(Servo, HarmonicBalancePredictsTheSimulatedLimitCycle) {
  // The seed's integrating process under its Z-N PID limit-cycles through a backlash; the
  // describing function predicts amplitude and period within the stated tolerances.
  const TransferFunction p1{{1.0}, {0.8, 1.0, 0.0}, 0.2};
  const PidParams pid = pid_from(ziegler_nichols(ultimate_point(p1)).pid, 0.01);
  for (const double d : {0.05, 0.1, 0.2}) {
    const auto predicted = predict_limit_cycles(p1, pid, d);
    ASSERT_EQ(predicted.size(), 1u);
    const auto sim = simulate_limit_cycle(p1, pid, d, 400.0);
    ASSERT_TRUE(sim) << "d = " << d;
    EXPECT_NEAR(sim->period_s, predicted[0].period_s, 0.02 * predicted[0].period_s) << d;
    EXPECT_NEAR(sim->amplitude, predicted[0].amplitude, 0.05 * predicted[0].amplitude) << d;
    EXPECT_NEAR(sim->output_amplitude, predicted[0].output_amplitude,
                0.05 * predicted[0].output_amplitude)
        << d;
  }
  // The stable process under its Z-N PID: no cycle predicted, and the simulated loop settles.
  const TransferFunction p2{{1.0}, {1.0, 4.0, 6.0, 4.0, 1.0}, 0.0};
  const PidParams pid2 = pid_from(ziegler_nichols(ultimate_point(p2)).pid, 0.01);
  EXPECT_TRUE(predict_limit_cycles(p2, pid2, 0.05).empty());
  ServoSetup s;
  s.pid = pid2;
  s.duration_s = 400.0;
  s.backlash_deadband = 0.05;
  const ServoTrace tr = run_servo(p2, s);
  EXPECT_FALSE(measure_oscillation(tr.t, tr.y_true, 1e-4).has_value());
}

}  // namespace
}  // namespace balancer

#include "balancer/config/ball_screw_file.hpp"
#include "balancer/servo/ball_screw_study.hpp"

namespace balancer {
namespace {

TEST(Servo, TheBallScrewAxisHuntsWithBacklashAndSettlesWithout) {
  const BallScrewParams p = load_ball_screw(BALANCER_CONFIG_DIR "/ball-screw.yaml");
  const BallScrewStudy st = ball_screw_study(p, {});
  EXPECT_FALSE(st.rigid.hunting.has_value());
  ASSERT_TRUE(st.backlash.hunting.has_value());
  // Of the order of half the gap (the describing-function argument), well below the whole gap.
  EXPECT_GT(st.backlash.hunting->amplitude, 0.25 * p.backlash_m);
  EXPECT_LT(st.backlash.hunting->amplitude, 1.0 * p.backlash_m);
  EXPECT_NEAR(st.backlash.metrics.steady_state_error, 0.0, p.backlash_m);
}

}  // namespace
}  // namespace balancer
