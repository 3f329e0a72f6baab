// The loop's receive step on its own (label "unit"): every frame queued reaches the device that
// claims it, beyond one batch too; what none claims is counted; the bus's link and error level
// are each an event when they change, and only then.
#include <gtest/gtest.h>
#include <linux/can/error.h>

#include "balancer/rt/loop/receive.hpp"
#include "loop_step_devices.hpp"

namespace balancer {
namespace {

using test::kMs;

InMemoryCanBusConfig open_bus() {
  InMemoryCanBusConfig bc;
  bc.filters = {{0, 0}};  // everything, so that frames no device claims arrive too
  bc.queue_frames = 4096;
  return bc;
}

TEST(ReceiveStep, EveryQueuedFrameReachesItsDeviceAndTheUnclaimedAreCounted) {
  test::StepDevices d;
  InMemoryCanBus bus(open_bus());
  const std::size_t batches = 3 * CanBus::kMaxBatch + 5;  // more than one receive call
  for (std::size_t i = 0; i < batches; ++i) {
    ASSERT_TRUE(
        bus.deliver(j1939::encode_angular_rate(3, d.dc.imu_source_address, {}), 1000 * kMs + i));
  }
  ASSERT_TRUE(bus.deliver(vesc::encode_status1(d.dc.left_controller_id, {}), 2000 * kMs));
  can_frame stranger{};
  stranger.can_id = 0x123;  // a standard id nobody on this bus sends
  stranger.len = 2;
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(bus.deliver(stranger, 2000 * kMs));
  EXPECT_EQ(receive_frames(bus, d.imu, d.left, d.right), 3u);
  EXPECT_EQ(d.imu.rate_time_ns(), 1000 * kMs + static_cast<std::int64_t>(batches) - 1)
      << "the newest of all the batches";
  EXPECT_EQ(d.left.status().last_status_ns, 2000 * kMs);
  EXPECT_EQ(d.right.status().last_status_ns, 0) << "nothing from the right driver";
  EXPECT_EQ(receive_frames(bus, d.imu, d.left, d.right), 0u) << "the bus is empty now";
}

TEST(ReceiveStep, TheLinkIsAnEventWhenItGoesAndWhenItComesBack) {
  test::StepDevices d;
  BusWatch watch;
  watch.note_link(d.bus, 1, d.log);
  EXPECT_TRUE(d.events().empty()) << "up, as at start";
  d.bus.set_link_up(false);
  watch.note_link(d.bus, 2, d.log);
  watch.note_link(d.bus, 3, d.log);
  d.bus.set_link_up(true);
  watch.note_link(d.bus, 4, d.log);
  const auto ev = d.events();
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].event, LoopEvent::kCanLink);
  EXPECT_EQ(ev[0].a, 0);
  EXPECT_EQ(ev[0].time_ns, 2);
  EXPECT_EQ(ev[1].a, 1);
  EXPECT_EQ(ev[1].time_ns, 4);
}

TEST(ReceiveStep, TheErrorLevelIsAnEventWhenItChanges) {
  test::StepDevices d;
  BusWatch watch;
  can_frame bus_off{};
  bus_off.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  bus_off.len = CAN_ERR_DLC;
  ASSERT_TRUE(d.bus.deliver(bus_off, 10));
  d.take();
  watch.note_error_level(d.bus, 11, d.log);
  watch.note_error_level(d.bus, 12, d.log);
  const auto ev = d.events();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].event, LoopEvent::kCanErrorLevel);
  EXPECT_EQ(ev[0].a, static_cast<std::int64_t>(CanErrorState::Level::kBusOff));
}

}  // namespace
}  // namespace balancer
