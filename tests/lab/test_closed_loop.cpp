// Closed-loop properties of the whole chain (sensors -> estimator -> controller -> plant).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "balancer/control/controllers.hpp"
#include "balancer/lab/closed_loop.hpp"
#include "balancer/lab/identify_gap.hpp"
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

// Issue 12: a controller that falls within a 60 s run has failed it. Every controller, on both
// backlash plants, the lab's pushes, two seeds.
TEST(ClosedLoop, EveryControllerStandsFor60sOnBothBacklashPlants) {
  const SimulationSetup c = paper();
  for (const auto plant : {BacklashModelKind::kSandwich, BacklashModelKind::kHysteresis}) {
    for (const std::uint64_t seed : {1u, 2u}) {
      RunOptions o = default_run_options(c);
      o.plant = plant;
      o.seed = seed;
      o.duration_s = 60.0;
      for (const ControllerKind k : kAllControllers) {
        auto controller = make_controller(k, c.robot, c.control);
        const RunResult r = run_closed_loop(c, *controller, o);
        EXPECT_FALSE(r.fell) << to_string(k) << ", " << to_string(plant) << ", seed " << seed;
        EXPECT_EQ(r.trace.size(), 60000u);
      }
    }
  }
}

// load-lqr designed on the shipped robot, the plant's robot off it: the gap halved and doubled,
// the body's mass and pitch inertia 20 % either way.
TEST(ClosedLoop, LoadLqrStandsWithTheGapAndTheBodyOffItsDesign) {
  const SimulationSetup c = paper();
  const auto scaled = [&](auto member, double factor) {
    RobotParams p = c.robot;
    p.*member *= factor;
    return p;
  };
  const std::vector<std::pair<const char*, RobotParams>> plants = {
      {"gap x0.5", scaled(&RobotParams::backlash_gap_motor_rad, 0.5)},
      {"gap x2", scaled(&RobotParams::backlash_gap_motor_rad, 2.0)},
      {"mass +20 %", scaled(&RobotParams::body_mass_kg, 1.2)},
      {"mass -20 %", scaled(&RobotParams::body_mass_kg, 0.8)},
      {"inertia +20 %", scaled(&RobotParams::body_inertia_kgm2, 1.2)},
      {"inertia -20 %", scaled(&RobotParams::body_inertia_kgm2, 0.8)}};
  for (const auto plant : {BacklashModelKind::kSandwich, BacklashModelKind::kHysteresis}) {
    for (const auto& [name, robot] : plants) {
      RunOptions o = default_run_options(c);
      o.plant = plant;
      o.duration_s = 60.0;
      o.plant_robot = robot;
      auto controller = make_controller(ControllerKind::kLoadLqr, c.robot, c.control);
      const RunResult r = run_closed_loop(c, *controller, o);
      EXPECT_FALSE(r.fell) << name << ", " << to_string(plant);
    }
  }
}

// Issue 12's target for the gap routine: within 10 % of the plant's gap in its 10 s, on both
// backlash plants, at half, once and twice the shipped gap. The plant's gap is the truth here;
// the identifier knows only the shipped robot.
TEST(ClosedLoop, TheGapRoutineFindsTheGapOnBothPlantsAtHalfOnceAndTwiceIt) {
  const SimulationSetup c = paper();
  for (const auto plant : {BacklashModelKind::kSandwich, BacklashModelKind::kHysteresis}) {
    for (const double factor : {0.5, 1.0, 2.0}) {
      RunOptions o = default_run_options(c);
      o.plant = plant;
      RobotParams robot = c.robot;
      robot.backlash_gap_motor_rad *= factor;
      o.plant_robot = robot;
      const GapIdentification g = identify_gap(c, o, GapDither{});
      const std::string what = std::string(to_string(plant)) + ", gap x" + std::to_string(factor);
      EXPECT_FALSE(g.fell) << what;
      EXPECT_DOUBLE_EQ(g.plant_gap_rad, robot.backlash_gap_motor_rad) << what;
      EXPECT_NEAR(g.estimate.gap_rad, g.plant_gap_rad, 0.1 * g.plant_gap_rad) << what;
      EXPECT_EQ(g.estimate.method,
                plant == BacklashModelKind::kSandwich ? GapMethod::kRebounds : GapMethod::kPlateaus)
          << what;
      EXPECT_DOUBLE_EQ(g.estimate.dither_s, 10.0) << what;
    }
  }
}

// The contact and wheel figures of summarize(), on a trace made by hand: 3 periods with contacts
// (one of them 2 contacts) in 2 s of steady samples.
TEST(Metrics, CountsGearContactsTheirSpeedsAndTheWheelsTravel) {
  RunResult r;
  for (int k = 0; k < 4000; ++k) {
    TraceSample s;
    s.t_s = k * 1e-3;
    s.wheel_rad = k == 3000 ? 2.5 : k == 1000 ? -9.0 : 0.5;  // -9 before the steady part
    r.trace.push_back(s);
  }
  r.trace[100].gear_contacts = 5;  // before the steady part: not counted
  r.trace[100].gear_contact_speed_rad_s = 100.0;
  r.trace[2500].gear_contacts = 1;
  r.trace[2500].gear_contact_speed_rad_s = 3.0;
  r.trace[3000].gear_contacts = 2;
  r.trace[3000].gear_contact_speed_rad_s = 7.0;
  r.trace[3999].gear_contacts = 1;
  r.trace[3999].gear_contact_speed_rad_s = 1.0;
  const RunMetrics m = summarize("x", r, 2.0, 1000.0);
  EXPECT_DOUBLE_EQ(m.gear_contacts_per_s, 4.0 / 2.0);
  EXPECT_DOUBLE_EQ(m.contact_speed_median_rad_s, 3.0);
  EXPECT_DOUBLE_EQ(m.contact_speed_max_rad_s, 7.0);
  EXPECT_DOUBLE_EQ(m.wheel_p2p_rad, 2.0);
}

}  // namespace
}  // namespace balancer
