// Estimators on synthetic data whose truth is known.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "balancer/estimation/backlash_estimator.hpp"
#include "balancer/estimation/tilt_filters.hpp"

namespace balancer {
namespace {

constexpr double kG = 9.81;
constexpr double kDt = 0.001;

struct Synthetic {
  double tilt, rate;
};
// Tilt 0.1 sin(2 pi 0.5 t) + 0.05 sin(2 pi 3 t).
Synthetic truth(double t) {
  const double w1 = 2 * std::numbers::pi * 0.5, w2 = 2 * std::numbers::pi * 3.0;
  return {0.1 * std::sin(w1 * t) + 0.05 * std::sin(w2 * t),
          0.1 * w1 * std::cos(w1 * t) + 0.05 * w2 * std::cos(w2 * t)};
}

TEST(AccelTilt, ReadsTheTiltFromGravity) {
  for (const double tilt : {-0.5, 0.0, 0.2, 1.0}) {
    EXPECT_NEAR(accel_tilt_rad(-kG * std::sin(tilt), kG * std::cos(tilt)), tilt, 1e-12);
  }
}

TEST(TiltKalman, ConvergesOnNoisyBiasedData) {
  TiltKalmanParams p;
  p.gyro_noise_rad_s = 0.0066;
  p.accel_tilt_noise_rad = 0.05;
  TiltKalman kf(p);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  const double bias = 0.03;  // rad/s
  double sq = 0.0;
  int count = 0;
  TiltEstimate e;
  for (int k = 0; k < 60000; ++k) {
    const double t = k * kDt;
    const Synthetic s = truth(t);
    const double ax = -kG * std::sin(s.tilt) + 0.3 * n(rng);
    const double az = kG * std::cos(s.tilt) + 0.3 * n(rng);
    e = kf.update(ax, az, s.rate + bias + 0.0066 * n(rng));
    if (t > 40.0) {
      sq += (e.tilt_rad - s.tilt) * (e.tilt_rad - s.tilt);
      ++count;
    }
  }
  EXPECT_NEAR(e.gyro_bias_rad_s, bias, 0.003);
  // The accelerometer's own tilt noise is 0.3/9.81 = 0.031 rad; the filter is far better.
  EXPECT_LT(std::sqrt(sq / count), 0.005);
}

TEST(ComplementaryFilter, TracksTheTiltWithAnUnbiasedGyro) {
  ComplementaryFilter cf(0.5, kDt);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  double worst = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const double t = k * kDt;
    const Synthetic s = truth(t);
    const TiltEstimate e =
        cf.update(-kG * std::sin(s.tilt) + 0.3 * n(rng), kG * std::cos(s.tilt) + 0.3 * n(rng),
                  s.rate + 0.0066 * n(rng));
    if (t > 5.0) worst = std::max(worst, std::abs(e.tilt_rad - s.tilt));
  }
  EXPECT_LT(worst, 0.01);
}

TEST(EncoderVelocity, FollowsAQuantisedRampAndStaysBoundedWhenSlow) {
  const double step = 2 * std::numbers::pi / 512;
  auto quantised = [&](double a) { return std::floor(a / step) * step; };
  EncoderVelocity v(150.0, kDt);
  double last = 0.0;
  for (int k = 0; k < 2000; ++k) last = v.update(quantised(50.0 * k * kDt));  // 50 rad/s
  EXPECT_NEAR(last, 50.0, 1.0);
  // Very slow: one count every 0.5 s (0.0245 rad/s). A plain difference would read 12 rad/s on a
  // count and 0 between; the observer stays near the true speed.
  EncoderVelocity slow(150.0, kDt);
  double peak = 0.0;
  for (int k = 0; k < 10000; ++k)
    peak = std::max(peak, std::abs(slow.update(quantised(0.0245 * k * kDt))));
  EXPECT_LT(peak, 1.0);
  // Stopped: the estimate decays to zero.
  for (int k = 0; k < 2000; ++k) last = v.update(quantised(100.0));
  EXPECT_NEAR(last, 0.0, 1e-6);
}

TEST(BacklashEstimator, EntersAtTheReversalAndLeavesAfterTheGap) {
  BacklashEstimatorParams p;
  p.gap_rad = 0.366;
  p.reversal_hysteresis_rad = 0.02;
  BacklashEstimator b(p);
  BacklashEstimate e = b.update(0.0);
  // Forward to 1.0 rad in 0.01 steps: contact, direction +1.
  for (int k = 1; k <= 100; ++k) e = b.update(0.01 * k);
  EXPECT_FALSE(e.backlash_mode);
  EXPECT_EQ(e.direction, 1);
  // Back: still contact until 0.02 below the turning point at 1.0.
  e = b.update(0.99);
  EXPECT_FALSE(e.backlash_mode);
  e = b.update(0.975);  // 0.025 back: reversal
  EXPECT_TRUE(e.backlash_mode);
  EXPECT_EQ(e.direction, -1);
  EXPECT_DOUBLE_EQ(e.reversal_angle_rad, 1.0);
  EXPECT_NEAR(e.backlash_rad, -(0.366 - 0.025), 1e-12);
  // Leaves backlash mode exactly when 2*alpha of travel from the turning point is done.
  e = b.update(1.0 - 0.365);
  EXPECT_TRUE(e.backlash_mode);
  EXPECT_NEAR(e.backlash_rad, -0.001, 1e-12);
  e = b.update(1.0 - 0.3661);
  EXPECT_FALSE(e.backlash_mode);
  EXPECT_DOUBLE_EQ(e.backlash_rad, 0.0);
}

TEST(BacklashEstimator, AReversalInsideTheGapRestartsTheCount) {
  BacklashEstimatorParams p;
  p.reversal_hysteresis_rad = 0.02;
  BacklashEstimator b(p);
  (void)b.update(0.0);
  for (int k = 1; k <= 50; ++k) (void)b.update(0.01 * k);  // to 0.5, forward
  BacklashEstimate e = b.update(0.4);                      // back 0.1: backlash, going -1
  ASSERT_TRUE(e.backlash_mode);
  e = b.update(0.45);  // forward again, 0.05 off the low
  EXPECT_TRUE(e.backlash_mode);
  EXPECT_EQ(e.direction, 1);
  EXPECT_DOUBLE_EQ(e.reversal_angle_rad, 0.4);
  EXPECT_NEAR(e.backlash_rad, 0.366 - 0.05, 1e-12);
}

TEST(BacklashEstimator, QuantisationNoiseIsNoReversal) {
  BacklashEstimatorParams p;
  p.reversal_hysteresis_rad = 0.0246;
  BacklashEstimator b(p);
  const double step = 2 * std::numbers::pi / 512;
  (void)b.update(0.0);
  for (int k = 1; k <= 10; ++k) (void)b.update(k * step);
  // Dithering by one count never triggers.
  for (int k = 0; k < 100; ++k) EXPECT_FALSE(b.update((10 - k % 2) * step).backlash_mode);
}

TEST(Estimators, RejectBadParameters) {
  EXPECT_THROW(ComplementaryFilter(0.0, kDt), std::invalid_argument);
  EXPECT_THROW(EncoderVelocity(1000.0, kDt), std::invalid_argument);
  BacklashEstimatorParams p;
  p.reversal_hysteresis_rad = 1.0;
  EXPECT_THROW(BacklashEstimator{p}, std::invalid_argument);
  TiltKalmanParams k;
  k.accel_tilt_noise_rad = 0.0;
  EXPECT_THROW(TiltKalman{k}, std::invalid_argument);
}

}  // namespace
}  // namespace balancer
