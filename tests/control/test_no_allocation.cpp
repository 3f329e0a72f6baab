// The controllers' cyclic calls make no heap allocation (counted at malloc, see
// support/alloc_counter.cpp); the estimator's are checked in tests/estimation/, the plant's in
// tests/sim/.
#include <gtest/gtest.h>

#include <cmath>

#include "balancer/config/simulation_file.hpp"
#include "balancer/control/controllers.hpp"
#include "support/alloc_counter.hpp"

namespace balancer {
namespace {

using test::CountAllocations;

SimulationSetup paper() {
  return load_simulation(BALANCER_CONFIG_DIR "/paper-robot.yaml");
}

TEST(NoAllocation, TheCounterCountsEvenOneSmallAllocation) {
  CountAllocations guard;
  auto* p = new int(3);
  const std::size_t n = guard.count();
  delete p;
  EXPECT_EQ(n, 1u);
}

TEST(NoAllocation, EveryControllerStep) {
  const SimulationSetup c = paper();
  for (const auto kind : kAllControllers) {
    auto controller = make_controller(kind, c.robot, c.control);
    double sink = 0.0;
    CountAllocations guard;
    for (int k = 0; k < 2000; ++k) {
      ControlInput in;
      in.tilt_rad = 0.3 * std::sin(k * 0.01);
      in.tilt_rate_rad_s = std::cos(k * 0.02);
      in.backlash_mode = (k / 7) % 2 == 0;
      in.backlash_rad = 0.1;
      sink += controller->step(in).voltage_V;
    }
    controller->reset();
    EXPECT_EQ(guard.count(), 0u) << to_string(kind);
    EXPECT_TRUE(std::isfinite(sink));
  }
}

}  // namespace
}  // namespace balancer
