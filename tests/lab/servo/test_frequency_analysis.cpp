// The servo study's frequency-domain tools against results worked out by hand (or by an
// independent iteration in the test), and the describing function against a numerical Fourier
// analysis of a backlash the test runs itself.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "balancer/servo/frequency_analysis.hpp"
#include "balancer/servo/servo.hpp"

namespace balancer {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(UltimatePoint, FourEqualLagsCrossAtOneRadPerSecond) {
  // 1/(1+s)^4: phase -4 atan(w) = -pi at w = 1; |G| = 1/(1+1)^2 = 1/4.
  const UltimatePoint u = ultimate_point({{1.0}, {1.0, 4.0, 6.0, 4.0, 1.0}, 0.0});
  EXPECT_NEAR(u.wu_rad_s, 1.0, 1e-12);
  EXPECT_NEAR(u.ku, 4.0, 1e-11);
  EXPECT_NEAR(u.tu_s, 2.0 * kPi, 1e-11);
}

TEST(UltimatePoint, IntegratorWithTwoLags) {
  // 1/(s(s+1)(s+2)): atan(w) + atan(w/2) = pi/2 <=> w^2/2 = 1; |G(j sqrt 2)| = 1/6.
  const UltimatePoint u = ultimate_point({{1.0}, poly_multiply({1, 0}, {1, 3, 2}), 0.0});
  EXPECT_NEAR(u.wu_rad_s, std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(u.ku, 6.0, 1e-10);
}

// w with atan(a w) + T w = target (monotone), by Newton's method: independent of the sweep.
double newton(double a, double delay, double target) {
  double w = 1.0;
  for (int i = 0; i < 100; ++i) {
    const double f = std::atan(a * w) + delay * w - target;
    const double df = a / (1.0 + a * a * w * w) + delay;
    w -= f / df;
  }
  return w;
}

TEST(UltimatePoint, DeadTimeOfTheSeedsIntegratingProcess) {
  // e^{-0.2 s} / (s (1 + 0.8 s)): -pi/2 - atan(0.8 w) - 0.2 w = -pi.
  const double w = newton(0.8, 0.2, kPi / 2.0);
  const UltimatePoint u = ultimate_point({{1.0}, {0.8, 1.0, 0.0}, 0.2});
  EXPECT_NEAR(u.wu_rad_s, w, 1e-10);
  EXPECT_NEAR(u.ku, w * std::sqrt(1.0 + 0.64 * w * w), 1e-9);
}

TEST(UltimatePoint, FirstOrderWithDelay) {
  // e^{-s} / (1 + s): atan(w) + w = pi.
  const double w = newton(1.0, 1.0, kPi);
  const UltimatePoint u = ultimate_point({{1.0}, {1.0, 1.0}, 1.0});
  EXPECT_NEAR(u.wu_rad_s, w, 1e-10);
  EXPECT_NEAR(u.ku, std::sqrt(1.0 + w * w), 1e-9);
}

TEST(UltimatePoint, ClearErrorsWhenThereIsNone) {
  try {
    (void)ultimate_point({{1.0}, {1.0, 1.0}, 0.0});
    FAIL() << "a first-order plant without delay has no phase crossover";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no phase crossover"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)ultimate_point({{-1.0}, {1.0, 1.0}, 1.0}), std::invalid_argument)
      << "negative static gain";
  EXPECT_THROW((void)ultimate_point({{1.0}, {0.0, 1.0}, 0.0}), std::invalid_argument)
      << "leading zero";
  EXPECT_THROW((void)ultimate_point({{1.0, 0.0, 0.0}, {1.0, 1.0}, 0.0}), std::invalid_argument)
      << "improper";
}

TEST(TransferFunction, CoefficientStrings) {
  EXPECT_EQ(parse_coefficients("1,4,6,4,1", "den"), (std::vector<double>{1, 4, 6, 4, 1}));
  EXPECT_EQ(parse_coefficients("0.8, 1, 0", "den"), (std::vector<double>{0.8, 1, 0}));
  EXPECT_EQ(parse_coefficients("-2.5e-1", "num"), (std::vector<double>{-0.25}));
  for (const char* bad : {"", "1,,2", "1,2,", "a", "1;2", "1,2x", "nan", "1e999"}) {
    EXPECT_THROW((void)parse_coefficients(bad, "--den"), std::invalid_argument) << bad;
  }
  try {
    (void)parse_coefficients("1,x", "--num");
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--num: 'x'"), std::string::npos) << e.what();
  }
}

TEST(ZieglerNichols, TheSeedsTableArithmetic) {
  // The seed's Ku = 4.115 and Tu = 6.217 s give its Kp = 2.469, Ki = 0.794, Kd = 1.918.
  const ZnRules r = ziegler_nichols({2.0 * kPi / 6.217, 4.115, 6.217});
  EXPECT_NEAR(r.pid.kp, 2.469, 5e-4);
  EXPECT_NEAR(r.pid.ti_s, 3.1085, 1e-9);
  EXPECT_NEAR(r.pid.td_s, 0.777125, 1e-9);
  EXPECT_NEAR(r.pid.ki, 0.794, 5e-4);
  EXPECT_NEAR(r.pid.kd, 1.918, 1e-3);  // the seed multiplied the rounded 2.469 and 0.777
  EXPECT_DOUBLE_EQ(r.p.kp, 0.5 * 4.115);
  EXPECT_DOUBLE_EQ(r.pi.kp, 0.4 * 4.115);
  EXPECT_DOUBLE_EQ(r.pi.ti_s, 0.8 * 6.217);
}

// First harmonic of a backlash driven by a sin(theta), computed by the test's own play operator
// and a Riemann sum over one period after a settling period.
std::complex<double> numeric_df(double d, double a) {
  const int n = 200000;
  double out = 0.0;
  std::complex<double> acc = 0.0;
  for (int k = 0; k < 2 * n; ++k) {
    const double th = 2.0 * kPi * k / n;
    const double in = a * std::sin(th);
    if (in > out + d / 2.0) out = in - d / 2.0;
    if (in < out - d / 2.0) out = in + d / 2.0;
    if (k >= n) acc += out * std::complex<double>(std::sin(th), std::cos(th));  // b1 + j a1
  }
  return acc * (2.0 / n) / a;  // N = (b1 + j a1) / a
}

TEST(BacklashDescribingFunction, MatchesTheFourierAnalysisOfABacklash) {
  for (const double ratio : {0.05, 0.3, 0.7, 1.0, 1.5, 1.9}) {  // d / a
    const double a = 2.0, d = ratio * a;
    const std::complex<double> n = backlash_describing_function(d, a);
    const std::complex<double> ref = numeric_df(d, a);
    EXPECT_NEAR(n.real(), ref.real(), 1e-4) << "d/a = " << ratio;
    EXPECT_NEAR(n.imag(), ref.imag(), 1e-4) << "d/a = " << ratio;
  }
}

TEST(BacklashDescribingFunction, LimitsAndErrors) {
  EXPECT_NEAR(std::abs(backlash_describing_function(0.0, 1.0) - 1.0), 0.0, 1e-15);
  EXPECT_NEAR(std::abs(backlash_describing_function(0.2, 0.1)), 0.0, 1e-12) << "a = d/2: N = 0";
  EXPECT_NEAR(
      std::abs(backlash_describing_function(1.0, 3.0) - backlash_describing_function(2.0, 6.0)),
      0.0, 1e-15)
      << "N depends on d/a only";
  try {
    (void)backlash_describing_function(0.1, 0.04);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("below d/2"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)backlash_describing_function(-0.1, 1.0), std::invalid_argument);
  EXPECT_THROW((void)backlash_describing_function(0.1, 0.0), std::invalid_argument);
}

TEST(LimitCycles, PredictedForTheIntegratingProcessNotForTheStableOne) {
  const TransferFunction p1{{1.0}, {0.8, 1.0, 0.0}, 0.2};
  const TransferFunction p2{{1.0}, {1.0, 4.0, 6.0, 4.0, 1.0}, 0.0};
  const auto pid_for = [](const TransferFunction& g) {
    return pid_from(ziegler_nichols(ultimate_point(g)).pid, 0.01);
  };
  const auto c1 = predict_limit_cycles(p1, pid_for(p1), 0.1);
  ASSERT_EQ(c1.size(), 1u);
  EXPECT_TRUE(c1[0].stable);
  // Harmonic balance holds at the solution.
  const auto l = p1.at_frequency(c1[0].w_rad_s) * pid_at_frequency(pid_for(p1), c1[0].w_rad_s);
  EXPECT_NEAR(std::abs(l * backlash_describing_function(0.1, c1[0].amplitude) + 1.0), 0.0, 1e-6);
  // The period does not depend on d, the amplitude is proportional to it.
  const auto c2 = predict_limit_cycles(p1, pid_for(p1), 0.3);
  ASSERT_EQ(c2.size(), 1u);
  EXPECT_NEAR(c2[0].period_s, c1[0].period_s, 1e-9);
  EXPECT_NEAR(c2[0].amplitude, 3.0 * c1[0].amplitude, 1e-9);
  EXPECT_TRUE(predict_limit_cycles(p2, pid_for(p2), 0.05).empty());
}

}  // namespace
}  // namespace balancer
