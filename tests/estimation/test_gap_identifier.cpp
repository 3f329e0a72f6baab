// The gap routine's identifier on signals whose gap is known by construction (a rigid
// flank-to-flank square wave, a rattle on a compliant drivetrain), realtime; its dither is
// tests/control/test_gap_dither.cpp's.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "balancer/config/config.hpp"
#include "balancer/control/gap_dither.hpp"
#include "balancer/estimation/gap_identifier.hpp"
#include "support/alloc_counter.hpp"

namespace balancer {
namespace {

const Config& paper() {
  static const Config c = load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  return c;
}

TEST(GapIdentifier, TheContactFrequencyIsTheSandwichModesOwn) {
  // The shipped shaft puts the drivetrain's contact mode at 35 Hz (config/paper-robot.yaml; the
  // model's linearisation checks it in tests/sim/test_robot_model.cpp): the identifier's w_c from
  // the same parameters, by the reduced-inertia formula, must land there.
  const GapIdentifierParams p = gap_identifier_params(paper());
  EXPECT_NEAR(p.contact_frequency_rad_s / (2.0 * std::numbers::pi), 35.0, 1.0);
}

// Feeds the identifier a motor angle from a deflection delta(t) with the IMU still: gyro 0,
// tilt 0, so phi = m (1 + n c_r / a_w), plus a drift (a line and a curve) in the motor angle as
// the load moving would put there. Quantised as a 512-count encoder.
template <typename Delta>
GapEstimate identify(const GapIdentifierParams& p, const GapDither& d, Delta delta) {
  GapIdentifier id(p);
  const double scale = 1.0 + p.gear_ratio * p.model.rotor_kgm2 / p.model.wheel_rate_kgm2;
  const double step = 2.0 * std::numbers::pi / 512.0;
  const auto cycles = static_cast<long>(std::lround(d.duration_s / p.period_s));
  for (long k = 0; k < cycles; ++k) {
    const double t = static_cast<double>(k) * p.period_s;
    const double drift = 3.0 * t + 0.4 * std::sin(0.7 * t);
    const double m = std::floor((delta(t) / scale + drift) / step) * step;
    id.update({m, 0.0, 0.0, 0.0, 0.0, gap_dither_V(d, t)});
  }
  return id.estimate();
}

TEST(GapIdentifier, ARigidGearsJumpsBetweenPlateausGiveItsGapTwistOrNot) {
  const GapIdentifierParams p = gap_identifier_params(paper());
  const GapDither d;
  for (const double gap : {0.183, 0.366, 0.732}) {
    for (const double twist_per_V : {0.0, 0.01}) {
      // Each reversal takes the rotor across in 10 ms, then holds it on the far flank, twisted by
      // the pressing torque (proportional to the dither).
      auto delta = [&](double t) {
        const double v = gap_dither_V(d, t);
        const double since = t - 0.1 * std::floor(t / 0.1 + 1e-9);  // as gap_dither_V rounds
        const double side = v > 0.0 ? 1.0 : -1.0;
        const double crossing = std::min(since / 0.01, 1.0);
        return side * (-0.5 * gap + crossing * gap) + twist_per_V * v;
      };
      const GapEstimate e = identify(p, d, delta);
      EXPECT_EQ(e.method, GapMethod::kPlateaus)
          << gap << ": " << e.rebounds << " rebounds, " << e.plateau_jumps << " jumps, plateaus "
          << e.plateau_gap_rad << ", rebounds " << e.rebound_gap_rad;
      EXPECT_NEAR(e.gap_rad, gap, 0.02 * gap) << "gap " << gap << ", twist " << twist_per_V;
      EXPECT_NEAR(e.dither_s, d.duration_s, 1e-9);
      EXPECT_GE(e.plateau_jumps, 80);
    }
  }
}

TEST(GapIdentifier, ACompliantGearsReboundsGiveItsGap) {
  // The rotor rattles between the flanks: free flight at v across the gap, then half an
  // oscillation at w_c on the compliance beyond each flank, and back.
  const GapIdentifierParams p = gap_identifier_params(paper());
  const double w = p.contact_frequency_rad_s;
  const GapDither d;
  for (const double gap : {0.183, 0.366, 0.732}) {
    const double v = 20.0;
    const double flight = gap / v;
    const double arc = std::numbers::pi / w;
    const double period = 2.0 * (flight + arc);
    auto delta = [&](double t) {
      double u = std::fmod(t, period);
      const double half = 0.5 * gap;
      if (u < flight) return -half + v * u;
      u -= flight;
      if (u < arc) return half + v / w * std::sin(w * u);
      u -= arc;
      if (u < flight) return half - v * u;
      u -= flight;
      return -half - v / w * std::sin(w * u);
    };
    const GapEstimate e = identify(p, d, delta);
    EXPECT_EQ(e.method, GapMethod::kRebounds) << gap;
    EXPECT_NEAR(e.gap_rad, gap, 0.03 * gap) << "gap " << gap;
  }
}

TEST(GapIdentifier, WithoutTheDitherItLearnsNothingAndResetForgets) {
  const GapIdentifierParams p = gap_identifier_params(paper());
  GapIdentifier id(p);
  for (int k = 0; k < 5000; ++k) id.update({0.01 * k, 0.0, 0.0, 0.0, 0.0, 0.0});
  EXPECT_TRUE(std::isnan(id.estimate().gap_rad));
  EXPECT_EQ(id.estimate().dither_s, 0.0);
  EXPECT_EQ(id.estimate().method, GapMethod::kNone);
  const GapDither d;
  for (int k = 0; k < 3000; ++k) id.update({0.0, 0.0, 0.0, 0.0, 0.0, gap_dither_V(d, k * 1e-3)});
  EXPECT_GT(id.estimate().dither_s, 2.9);
  id.reset();
  EXPECT_EQ(id.estimate().dither_s, 0.0);
  EXPECT_EQ(id.estimate().plateau_jumps, 0);
}

TEST(GapIdentifier, UpdateIsRealtime) {
  static_assert(noexcept(std::declval<GapIdentifier&>().update(GapSample{})));
  const GapIdentifierParams p = gap_identifier_params(paper());
  GapIdentifier id(p);
  const GapDither d;
  test::CountAllocations count;
  for (int k = 0; k < 10000; ++k) {
    id.update({0.3 * std::sin(0.05 * k), 0.01, 0.0, 0.01, 0.1, gap_dither_V(d, k * 1e-3)});
  }
  EXPECT_EQ(count.count(), 0U);
}

TEST(GapIdentifier, RejectsParametersItCannotWorkWith) {
  GapIdentifierParams p = gap_identifier_params(paper());
  p.contact_frequency_rad_s = 0.0;
  EXPECT_THROW(GapIdentifier{p}, std::invalid_argument);
  p = gap_identifier_params(paper());
  p.plateau_to_s = p.plateau_from_s;
  EXPECT_THROW(GapIdentifier{p}, std::invalid_argument);
  p = gap_identifier_params(paper());
  p.turn_hysteresis_rad = -1.0;
  EXPECT_THROW(GapIdentifier{p}, std::invalid_argument);
}

}  // namespace
}  // namespace balancer
