// The transfer-function plant against closed-form responses: it is exact at the samples for a
// held input, with any dead time; the backlash and the noise do what they say.
#include <gtest/gtest.h>

#include <cmath>

#include "balancer/servo/tf_plant.hpp"

namespace balancer {
namespace {

std::vector<double> step_response(const TransferFunction& g, double h, int n) {
  TfPlant p(g, {h, 0.0, 0.0, 1});
  std::vector<double> y;
  for (int k = 0; k < n; ++k) {
    y.push_back(p.output());
    p.step(1.0);
  }
  return y;
}

TEST(TfPlant, FirstOrderIsExactAtTheSamples) {
  const auto y = step_response({{1.0}, {1.0, 1.0}, 0.0}, 0.1, 50);
  for (int k = 0; k < 50; ++k) EXPECT_NEAR(y[k], 1.0 - std::exp(-0.1 * k), 1e-13) << k;
}

TEST(TfPlant, FractionalDeadTimeIsExact) {
  // e^{-0.25 s}/(1+s) at h = 0.1: 2 whole periods and half of one.
  const auto y = step_response({{2.0}, {1.0, 1.0}, 0.25}, 0.1, 60);
  for (int k = 0; k < 60; ++k) {
    const double t = 0.1 * k;
    EXPECT_NEAR(y[k], t > 0.25 ? 2.0 * (1.0 - std::exp(-(t - 0.25))) : 0.0, 1e-12) << k;
  }
}

TEST(TfPlant, SecondOrderUnderdamped) {
  // w^2 / (s^2 + 2 z w s + w^2), z = 0.2, w = 3.
  const double z = 0.2, w = 3.0, wd = w * std::sqrt(1.0 - z * z);
  const auto y = step_response({{w * w}, {1.0, 2.0 * z * w, w * w}, 0.0}, 0.05, 200);
  for (int k = 0; k < 200; ++k) {
    const double t = 0.05 * k;
    const double exact =
        1.0 -
        std::exp(-z * w * t) * (std::cos(wd * t) + z / std::sqrt(1.0 - z * z) * std::sin(wd * t));
    EXPECT_NEAR(y[k], exact, 1e-12) << k;
  }
}

TEST(TfPlant, IntegratorAndBiproper) {
  const auto ramp = step_response({{0.5}, {1.0, 0.0}, 0.0}, 0.1, 20);
  for (int k = 0; k < 20; ++k) EXPECT_NEAR(ramp[k], 0.05 * k, 1e-13);
  // (s + 2)/(s + 1): 2 - e^{-t} once the step has reached the process (from the second sample).
  const auto y = step_response({{1.0, 2.0}, {1.0, 1.0}, 0.0}, 0.1, 30);
  EXPECT_NEAR(y[0], 0.0, 1e-15);
  for (int k = 1; k < 30; ++k) EXPECT_NEAR(y[k], 2.0 - std::exp(-0.1 * k), 1e-12) << k;
}

TEST(TfPlant, BacklashHoldsOnReversalUntilTheGapIsCrossed) {
  TfPlant p({{1.0}, {1.0, 1.0}, 0.0}, {0.1, 0.2, 0.0, 1});
  const double in[] = {0.05, 0.3, 0.25, 0.05, -0.2, 0.0};
  const double out[] = {0.0, 0.2, 0.2, 0.15, -0.1, -0.1};
  for (int i = 0; i < 6; ++i) {
    p.step(in[i]);
    EXPECT_NEAR(p.backlash_output(), out[i], 1e-15) << i;
  }
}

TEST(TfPlant, NoiseHasTheGivenSpreadAndDependsOnlyOnTheSeed) {
  TfPlant a({{1.0}, {1.0, 1.0}, 0.0}, {0.01, 0.0, 0.05, 7});
  TfPlant b({{1.0}, {1.0, 1.0}, 0.0}, {0.01, 0.0, 0.05, 7});
  double sum_sq = 0.0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double ma = a.measure(), mb = b.measure();
    EXPECT_EQ(ma, mb);
    sum_sq += (ma - a.output()) * (ma - a.output());
    a.step(1.0);
    b.step(1.0);
  }
  EXPECT_NEAR(std::sqrt(sum_sq / n), 0.05, 0.05 * 0.03);
}

TEST(TfPlant, SetUpErrorsAreNamed) {
  EXPECT_THROW(TfPlant({{1.0}, {1.0, 1.0}, 0.0}, {0.0, 0.0, 0.0, 1}), std::invalid_argument);
  EXPECT_THROW(TfPlant({{1.0}, {1.0, 1.0}, -1.0}, {0.1, 0.0, 0.0, 1}), std::invalid_argument);
  EXPECT_THROW(TfPlant({{1.0}, {1.0, 1.0}, 0.0}, {0.1, -0.1, 0.0, 1}), std::invalid_argument);
}

}  // namespace
}  // namespace balancer
