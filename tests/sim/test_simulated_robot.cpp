// The simulated robot of balancer-sim, held on its stand (--held).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "balancer/config/simulation_file.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/sim/simulated_robot.hpp"

namespace balancer {
namespace {

// Held for good (balancer-sim --held), the robot stays at its initial tilt, wheels still, whatever
// the motors are told; held until driven, the same commands let it go and move it.
TEST(SimulatedRobot, HeldForGoodItStaysPutWhateverTheMotorsDo) {
  const SimulationSetup c = load_simulation(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  SimulatedRobot held(simulated_robot_params(c), 0.05, {}, 1, {}, Held::kAlways);
  SimulatedRobot let_go(simulated_robot_params(c), 0.05, {}, 1, {}, Held::kUntilDriven);
  const RobotState start = held.state();
  const std::uint16_t counts = held.encoder_counts();
  for (int n = 0; n < 500; ++n) {
    for (SimulatedRobot* w : {&held, &let_go}) {
      // Both wheels forward: the motors are mounted mirrored (devices.*_sign).
      EXPECT_EQ(
          w->on_frame(vesc::set_duty(c.devices.left_controller_id, 0.5 * c.devices.left_sign)), 1u);
      EXPECT_EQ(
          w->on_frame(vesc::set_duty(c.devices.right_controller_id, 0.5 * c.devices.right_sign)),
          2u);
      w->step();
    }
  }
  EXPECT_EQ(start.tilt_rad, 0.05);
  EXPECT_EQ(held.state().tilt_rad, start.tilt_rad);
  EXPECT_EQ(held.state().tilt_rate_rad_s, 0.0);
  EXPECT_EQ(held.state().wheel_rad, start.wheel_rad);
  EXPECT_EQ(held.state().motor_rad, start.motor_rad);
  EXPECT_EQ(held.encoder_counts(), counts);
  EXPECT_LT(held.released_at_s(), 0.0);
  EXPECT_NE(held.applied_V(), 0.0) << "the bridges drive; only the robot does not move";
  EXPECT_EQ(let_go.released_at_s(), 0.0) << "let go in the first period it was driven";
  EXPECT_GT(std::abs(let_go.state().wheel_rad - start.wheel_rad), 0.1)
      << "half duty for half a second turns it";
}

}  // namespace
}  // namespace balancer
