// The estimator's cyclic update makes no heap allocation (counted at malloc, see
// support/alloc_counter.cpp).
#include <gtest/gtest.h>

#include <cmath>

#include "balancer/config/simulation_file.hpp"
#include "balancer/estimation/state_estimator.hpp"
#include "support/alloc_counter.hpp"

namespace balancer {
namespace {

using test::CountAllocations;

SimulationSetup paper() {
  return load_simulation(BALANCER_CONFIG_DIR "/paper-robot.yaml");
}

TEST(NoAllocation, EstimatorUpdate) {
  const SimulationSetup c = paper();
  for (const auto filter : {TiltFilterKind::kKalman, TiltFilterKind::kComplementary}) {
    StateEstimatorParams p = c.estimation;
    p.tilt_filter = filter;
    StateEstimator e(p);
    double sink = 0.0;
    CountAllocations guard;
    for (int k = 0; k < 2000; ++k) {
      Measurements m;
      m.accel_x_mps2 = 0.1 * std::sin(k * 0.01);
      m.gyro_rad_s = 0.05;
      m.motor_angle_rad = std::sin(k * 0.05);
      const EstimatedState s = e.update(m, k % 500 != 0);  // the load observer both ways
      sink += s.tilt_rad + s.load.wheel_rate_rad_s;
    }
    EXPECT_EQ(guard.count(), 0u);
    EXPECT_TRUE(std::isfinite(sink));
  }
}

}  // namespace
}  // namespace balancer
