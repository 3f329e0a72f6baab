// The plant's cyclic calls make no heap allocation (counted at malloc, see
// support/alloc_counter.cpp): the robot model's step, the sensors, the power stage, the pushes.
#include <gtest/gtest.h>

#include <cmath>

#include "balancer/config/simulation_file.hpp"
#include "balancer/sim/disturbance.hpp"
#include "balancer/sim/power_stage.hpp"
#include "balancer/sim/robot_model.hpp"
#include "balancer/sim/sensors.hpp"
#include "support/alloc_counter.hpp"

namespace balancer {
namespace {

using test::CountAllocations;

SimulationSetup paper() {
  return load_simulation(BALANCER_CONFIG_DIR "/paper-robot.yaml");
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
