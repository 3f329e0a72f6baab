// The bus without a kernel: CAN_RAW's filter rule and the in-memory bus (filters, bounded queue,
// error frames, sent frames).
#include <gtest/gtest.h>

#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/drivers/vesc_protocol.hpp"

namespace balancer {
namespace {

can_frame frame(canid_t id, std::uint8_t len = 0) {
  can_frame f{};
  f.can_id = id;
  f.len = len;
  return f;
}

// Expected values from the rule in linux/can.h: a filter matches when
// received_can_id & mask == can_id & mask, CAN_INV_FILTER inverting it.
TEST(CanFilters, TheKernelsRuleForDataFramesAndTheErrorMaskForErrorFrames) {
  const can_filter vesc1 = {CAN_EFF_FLAG | 0x01, CAN_EFF_FLAG | CAN_RTR_FLAG | 0x1FFF00FF};
  const std::span<const can_filter> one(&vesc1, 1);
  EXPECT_TRUE(passes_filters(frame(CAN_EFF_FLAG | 0x0901), one, 0));   // STATUS of VESC 1
  EXPECT_TRUE(passes_filters(frame(CAN_EFF_FLAG | 0x1B01), one, 0));   // STATUS_5
  EXPECT_FALSE(passes_filters(frame(CAN_EFF_FLAG | 0x0902), one, 0));  // VESC 2
  EXPECT_FALSE(passes_filters(frame(0x001), one, 0)) << "a standard frame: the EFF flag differs";
  EXPECT_FALSE(passes_filters(frame(CAN_EFF_FLAG | CAN_RTR_FLAG | 0x0901), one, 0));
  EXPECT_FALSE(passes_filters(frame(CAN_EFF_FLAG | 0x10901), one, 0)) << "bits 28..16 set";
  EXPECT_FALSE(passes_filters(frame(CAN_EFF_FLAG | 0x0901), {}, 0)) << "no filter, no frame";
  const can_filter all = {0, 0};
  EXPECT_TRUE(passes_filters(frame(0x123), std::span(&all, 1), 0));
  const can_filter not_sync = {CAN_INV_FILTER | 0x080, CAN_SFF_MASK};
  EXPECT_FALSE(passes_filters(frame(0x080), std::span(&not_sync, 1), 0));
  EXPECT_TRUE(passes_filters(frame(0x081), std::span(&not_sync, 1), 0));
  // An SFF-only filter (EFF flag in the mask, not in the id) compares the 11 id bits alone.
  const can_filter sff = {0x123 | 0x1000, CAN_EFF_FLAG | CAN_RTR_FLAG | 0x1FFF};
  EXPECT_TRUE(passes_filters(frame(0x123), std::span(&sff, 1), 0)) << "bit 12 is not an SFF bit";
  EXPECT_FALSE(passes_filters(frame(CAN_EFF_FLAG | 0x1123), std::span(&sff, 1), 0));
  // Error frames: only by class, through the error mask or an error-class filter (CAN_ERR_FLAG
  // in its mask); never through a data filter.
  EXPECT_FALSE(passes_filters(frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF), std::span(&all, 1), 0));
  EXPECT_TRUE(passes_filters(frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF), {}, CAN_ERR_BUSOFF));
  EXPECT_FALSE(passes_filters(frame(CAN_ERR_FLAG | CAN_ERR_LOSTARB), {}, kDefaultErrorMask));
  const can_filter lostarb = {0, CAN_ERR_FLAG | CAN_ERR_LOSTARB};
  EXPECT_TRUE(passes_filters(frame(CAN_ERR_FLAG | CAN_ERR_LOSTARB), std::span(&lostarb, 1), 0));
  EXPECT_FALSE(passes_filters(frame(0x123), std::span(&lostarb, 1), 0));
}

InMemoryCanBus vesc1_bus(std::size_t queue = 1024, std::size_t sent = 4096) {
  InMemoryCanBusConfig c;
  c.filters = {{CAN_EFF_FLAG | 0x01, CAN_EFF_FLAG | CAN_RTR_FLAG | 0x1FFF00FF}};
  c.queue_frames = queue;
  c.sent_frames = sent;
  return InMemoryCanBus(c);
}

TEST(InMemoryCanBus, DeliversFilteredFramesInOrderWithTheirStampsAndCountsWhatItDrops) {
  InMemoryCanBus bus = vesc1_bus(3);
  EXPECT_FALSE(bus.deliver(vesc::encode_status1(2, {}), 1)) << "filtered out";
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(bus.deliver(vesc::encode_status1(1, {i, 0.0, 0.0}), 10 + i), i < 3);
  }
  EXPECT_EQ(bus.counters().kernel_drops, 1u) << "the fourth did not fit the queue";
  std::array<RxFrame, 2> rx;
  ASSERT_EQ(bus.receive(rx), 2u);
  EXPECT_EQ(vesc::decode_status1(rx[0].frame)->erpm, 0);
  EXPECT_EQ(rx[0].rx_time_ns, 10);
  EXPECT_EQ(rx[1].rx_time_ns, 11);
  ASSERT_EQ(bus.receive(rx), 1u);
  EXPECT_EQ(vesc::decode_status1(rx[0].frame)->erpm, 2);
  EXPECT_EQ(bus.receive(rx), 0u);
  EXPECT_EQ(bus.counters().rx_frames, 3u);
  EXPECT_EQ(bus.load().frames(), 3u);
}

TEST(InMemoryCanBus, ErrorFramesAreDecodedNotReturned) {
  InMemoryCanBus bus = vesc1_bus();
  can_frame passive = frame(CAN_ERR_FLAG | CAN_ERR_CRTL, CAN_ERR_DLC);
  passive.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  ASSERT_TRUE(bus.deliver(passive, 5));
  ASSERT_FALSE(bus.deliver(frame(CAN_ERR_FLAG | CAN_ERR_LOSTARB, CAN_ERR_DLC), 6))
      << "not in the default error mask";
  std::array<RxFrame, 4> rx;
  EXPECT_EQ(bus.receive(rx), 0u);
  EXPECT_EQ(bus.errors().level, CanErrorState::Level::kPassive);
  EXPECT_EQ(bus.errors().error_frames, 1u);
  EXPECT_EQ(bus.counters().rx_frames, 0u);
}

TEST(InMemoryCanBus, KeepsWhatWasSentAndFailsSendsAsAFullQueueWould) {
  InMemoryCanBus bus = vesc1_bus(8, 3);
  bus.set_now(42);
  EXPECT_EQ(bus.now_ns(), 42);
  EXPECT_TRUE(bus.send(vesc::set_duty(1, 0.5)));
  bus.fail_next_sends(1);
  EXPECT_FALSE(bus.send(vesc::set_duty(1, 0.25)));
  EXPECT_TRUE(bus.send(vesc::set_duty(2, -0.5)));
  EXPECT_TRUE(bus.send(vesc::set_duty(2, 0.0)));
  EXPECT_FALSE(bus.send(vesc::set_duty(2, 0.0))) << "three kept: the fourth finds no room";
  EXPECT_EQ(bus.counters().tx_frames, 3u);
  EXPECT_EQ(bus.counters().tx_enobufs, 2u);
  const std::vector<can_frame> sent = bus.take_sent();
  ASSERT_EQ(sent.size(), 3u);
  EXPECT_EQ(vesc::decode_duty(sent[0]).value_or(9), 0.5);
  EXPECT_EQ(vesc::decode_duty(sent[1]).value_or(9), -0.5);
  EXPECT_TRUE(bus.take_sent().empty());
  EXPECT_TRUE(bus.send(vesc::set_duty(1, 0.1))) << "room again once taken";
}

}  // namespace
}  // namespace balancer
