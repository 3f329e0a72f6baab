// The cyclic calls make no heap allocation (counted at malloc, see support/alloc_counter.cpp).
#include <gtest/gtest.h>

#include <cmath>

#include "balancer/config/simulation_file.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/sim/disturbance.hpp"
#include "balancer/sim/power_stage.hpp"
#include "balancer/sim/sensors.hpp"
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

TEST(NoAllocation, PlantSensorsPowerStageAndDisturbances) {
  const SimulationSetup c = paper();
  const PowerStage power(c.power);
  const DisturbanceSequence pushes(c.simulation.disturbance, 10.0, 1);
  SensorModel sensors(c.sensors, 1);
  for (const auto kind :
       {BacklashModelKind::kNone, BacklashModelKind::kHysteresis, BacklashModelKind::kSandwich}) {
    const RobotModel m(c.robot, kind);
    RobotState s = m.rest_state(0.01);
    double sink = 0.0;
    CountAllocations guard;
    for (int k = 0; k < 4000; ++k) {  // +-6 V every 10 ms: the gear rattles
      const double v = power.apply((k / 200) % 2 ? 6.0 : -6.0);
      m.step(s, {v, pushes.torque_Nm(k * 5e-5)}, 5e-5);
      sink += sensors.sample(s, m.accelerations(s, {v, 0.0}), c.robot).gyro_rad_s;
    }
    EXPECT_EQ(guard.count(), 0u) << to_string(kind);
    EXPECT_TRUE(std::isfinite(sink));
  }
}

}  // namespace
}  // namespace balancer
