// Closed-loop properties of the whole chain (sensors -> estimator -> controller -> plant).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "balancer/control/controllers.hpp"
#include "balancer/lab/closed_loop.hpp"
#include "balancer/lab/metrics.hpp"

namespace balancer {
namespace {

SimulationSetup paper() {
  return load_simulation(BALANCER_CONFIG_DIR "/paper-robot.yaml");
}

TEST(ClosedLoop, LqrBalancesTheBacklashFreeRobotFrom01Rad) {
  const SimulationSetup c = paper();
  auto lqr = make_controller(ControllerKind::kLqr, c.robot, c.control);
  RunOptions o = default_run_options(c);
  o.plant = BacklashModelKind::kNone;
  o.disturbances = false;
  o.duration_s = 10.0;
  o.initial_tilt_rad = 0.1;
  const RunResult r = run_closed_loop(c, *lqr, o);
  ASSERT_FALSE(r.fell);
  double worst_late = 0.0;
  for (const auto& s : r.trace) {
    if (s.t_s >= 8.0) worst_late = std::max(worst_late, std::abs(s.tilt_rad));
  }
  EXPECT_LT(worst_late, 0.01);  // upright to within the sensors' bias after 8 s
}

TEST(ClosedLoop, SameSeedSameNumbersBitForBit) {
  const SimulationSetup c = paper();
  RunOptions o = default_run_options(c);
  o.duration_s = 3.0;
  auto a = make_controller(ControllerKind::kWeighted, c.robot, c.control);
  auto b = make_controller(ControllerKind::kWeighted, c.robot, c.control);
  const RunResult ra = run_closed_loop(c, *a, o);
  const RunResult rb = run_closed_loop(c, *b, o);
  ASSERT_EQ(ra.trace.size(), rb.trace.size());
  for (std::size_t i = 0; i < ra.trace.size(); ++i) {
    ASSERT_EQ(ra.trace[i].tilt_rad, rb.trace[i].tilt_rad) << i;
    ASSERT_EQ(ra.trace[i].voltage_applied_V, rb.trace[i].voltage_applied_V) << i;
  }
  o.seed += 1;
  auto d = make_controller(ControllerKind::kWeighted, c.robot, c.control);
  const RunResult rd = run_closed_loop(c, *d, o);
  EXPECT_NE(rd.trace.back().tilt_rad, ra.trace.back().tilt_rad);
}

}  // namespace
}  // namespace balancer
