// The loop's send step on its own (label "unit"): a stop is zero duty to both drivers; a drive
// goes out with the mounting signs; the fault-code requests name each driver; every failed send
// is counted. Read back from the frames as a VESC decodes them.
#include <gtest/gtest.h>

#include "balancer/rt/loop/motor_output.hpp"
#include "loop_step_devices.hpp"

namespace balancer {
namespace {

struct Output : test::StepDevices {
  MotorOutput out{bus, left, right, 1.0, -1.0};
  /// The duty each frame sent asks of its driver: (controller id, duty).
  std::vector<std::pair<std::uint8_t, double>> duties() {
    std::vector<std::pair<std::uint8_t, double>> r;
    for (const can_frame& f : bus.take_sent()) {
      const auto a = vesc::address_of(f);
      const auto duty = vesc::decode_duty(f);
      if (a && duty && a->packet == vesc::Packet::kSetDuty) r.emplace_back(a->controller_id, *duty);
    }
    return r;
  }
};

TEST(MotorOutput, AStopIsZeroDutyToBothDrivers) {
  Output o;
  EXPECT_EQ(o.out.stop(), 0u);
  const auto sent = o.duties();
  ASSERT_EQ(sent.size(), 2u);
  EXPECT_EQ(sent[0], std::make_pair(o.dc.left_controller_id, 0.0));
  EXPECT_EQ(sent[1], std::make_pair(o.dc.right_controller_id, 0.0));
  EXPECT_FALSE(o.out.drove());
}

TEST(MotorOutput, ADriveGoesOutWithTheMountingSigns) {
  Output o;
  ControlOutput u;
  u.voltage_V = 3.0;
  EXPECT_EQ(o.out.drive(u, {0.25, 0.3}), 0u);
  const auto sent = o.duties();
  ASSERT_EQ(sent.size(), 2u);
  EXPECT_EQ(sent[0].first, o.dc.left_controller_id);
  EXPECT_NEAR(sent[0].second, 0.25, 1e-5);  // the frame's resolution: 1e-5
  EXPECT_EQ(sent[1].first, o.dc.right_controller_id);
  EXPECT_NEAR(sent[1].second, -0.3, 1e-5);
  EXPECT_TRUE(o.out.drove());
  EXPECT_EQ(o.out.output().voltage_V, 3.0);
  EXPECT_EQ(o.out.signed_duty()[1], -0.3);
  o.out.forget_drive();
  EXPECT_FALSE(o.out.drove());
  (void)o.out.stop();
  EXPECT_EQ(o.out.output().voltage_V, 0.0) << "what the motors were last told: nothing";
  EXPECT_EQ(o.out.signed_duty()[0], 0.0);
}

TEST(MotorOutput, EveryFailedSendIsCounted) {
  Output o;
  o.bus.fail_next_sends(1);
  EXPECT_EQ(o.out.stop(), 1u);
  o.bus.fail_next_sends(2);
  EXPECT_EQ(o.out.drive({}, {0.1, 0.1}), 2u);
  o.bus.fail_next_sends(2);
  EXPECT_EQ(o.out.request_faults(), 2u);
}

TEST(MotorOutput, TheFaultRequestsAskEachDriverOnce) {
  Output o;
  EXPECT_EQ(o.out.request_faults(), 0u);
  const auto sent = o.bus.take_sent();
  ASSERT_EQ(sent.size(), 2u);
  EXPECT_EQ(vesc::decode_fault_request(sent[0], o.dc.left_controller_id), o.dc.host_id);
  EXPECT_EQ(vesc::decode_fault_request(sent[1], o.dc.right_controller_id), o.dc.host_id);
}

TEST(MotorOutput, DutyIsTheVoltageOverEachDriversOwnBatteryReading) {
  test::StepDevices d;
  d.feed_all(1, {.input_V = 12.0}, {.input_V = 10.0});
  const auto duty = duty_for(3.0, d.left, d.right);
  EXPECT_NEAR(duty[0], 0.25, 1e-12);
  EXPECT_NEAR(duty[1], 0.3, 1e-12);
}

}  // namespace
}  // namespace balancer
