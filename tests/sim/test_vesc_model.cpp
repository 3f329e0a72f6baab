// The simulator's VESC firmware (balancer-sim): the duty it holds until its timeout, what it does
// in a fault, its status frames at their rates.
#include <gtest/gtest.h>

#include <cstdint>

#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/sim/vesc_model.hpp"

namespace balancer {
namespace {

constexpr std::int64_t kMs = 1000000;

TEST(VescModel, HoldsTheLastDutyUntilItsTimeoutAndReleasesOnZero) {
  VescModel v(1, 1.0, 100.0, 10.0, 10.0);
  EXPECT_FALSE(v.duty(0)) << "released before the first command";
  EXPECT_FALSE(v.on_frame(vesc::set_duty(2, 0.5), 0)) << "another VESC's";
  EXPECT_TRUE(v.on_frame(vesc::set_duty(1, 0.5), 10 * kMs));
  EXPECT_EQ(v.duty(10 * kMs + 1000 * kMs).value_or(0), 0.5) << "at the timeout: still held";
  EXPECT_FALSE(v.timed_out(1010 * kMs));
  EXPECT_TRUE(v.timed_out(1010 * kMs + 1));
  EXPECT_FALSE(v.duty(1010 * kMs + 1)) << "the firmware released the motor";
  EXPECT_TRUE(v.on_frame(vesc::set_duty(vesc::kBroadcastId, -0.25), 2000 * kMs));
  EXPECT_EQ(v.duty(2000 * kMs).value_or(0), -0.25) << "a broadcast command is for every VESC";
  EXPECT_TRUE(v.on_frame(vesc::set_duty(1, 0.0), 2001 * kMs));
  EXPECT_FALSE(v.duty(2001 * kMs)) << "zero duty releases";
  EXPECT_EQ(v.commands(), 3u);
}

TEST(VescModel, InAFaultItLetsGoAndAnswersItsFaultCodeToWhoeverAsked) {
  VescModel v(1, 1.0, 100.0, 10.0, 10.0);
  EXPECT_TRUE(v.on_frame(vesc::set_duty(1, 0.5), 0));
  v.set_fault(5);
  EXPECT_FALSE(v.duty(kMs)) << "the firmware stops the motor in a fault";
  EXPECT_FALSE(v.take_request());
  EXPECT_FALSE(v.on_frame(vesc::request_fault_code(2, 0xFE), kMs)) << "to the other VESC";
  EXPECT_FALSE(v.take_request());
  EXPECT_FALSE(v.on_frame(vesc::request_fault_code(1, 0xFE), kMs)) << "a request, not a command";
  EXPECT_EQ(v.take_request(), 0xFE);
  EXPECT_FALSE(v.take_request()) << "one answer per request";
  EXPECT_EQ(v.fault(), 5);
  v.set_fault(0);
  EXPECT_EQ(v.duty(2 * kMs).value_or(0), 0.5) << "the fault gone, the command holds again";
}

TEST(VescModel, SendsItsStatusFramesAtTheirRatesExactly) {
  VescModel v(1, 1.0, 100.0, 20.0, 10.0);
  int status1 = 0, status4 = 0, status5 = 0;
  for (std::int64_t t = 0; t < 1000 * kMs; t += kMs) {  // one second of 1 ms periods
    const VescModel::Due d = v.due(t);
    status1 += d.status1;
    status4 += d.status4;
    status5 += d.status5;
    if (d.status1) {
      EXPECT_EQ(t % (10 * kMs), 0) << "STATUS every 10 ms on the dot";
    }
  }
  EXPECT_EQ(status1, 100);
  EXPECT_EQ(status4, 20);
  EXPECT_EQ(status5, 10);
}

}  // namespace
}  // namespace balancer
