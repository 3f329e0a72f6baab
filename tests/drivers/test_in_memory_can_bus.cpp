// The buses without a kernel: CAN_RAW's filter rule, the in-memory bus (filters, bounded queue,
// error frames, sent frames), the SYNC frame, and the simulated clock that splits a bus into
// periods at each SYNC.
#include <gtest/gtest.h>

#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/lockstep_protocol/sync_frame.hpp"
#include "balancer/rt/lockstep/sim_time_bus.hpp"

namespace balancer {
namespace {

constexpr std::int64_t kMs = 1000000;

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

TEST(SyncFrame, CarriesThePeriodNumberBigEndianInAStandardFrame) {
  const can_frame f = sync_frame::encode(0x0102030405060708ULL);
  EXPECT_EQ(f.can_id, 0x080u);
  EXPECT_EQ(f.len, 8);
  EXPECT_EQ(f.data[0], 0x01);
  EXPECT_EQ(f.data[7], 0x08);
  EXPECT_EQ(sync_frame::decode(f).value_or(0), 0x0102030405060708ULL);
  can_frame eff = f;
  eff.can_id |= CAN_EFF_FLAG;
  EXPECT_FALSE(sync_frame::decode(eff)) << "0x080 extended is another protocol's frame";
  can_frame canopen = f;
  canopen.len = 1;
  EXPECT_FALSE(sync_frame::decode(canopen)) << "a CANopen SYNC with a counter is not ours";
  EXPECT_TRUE(passes_filters(f, std::span(&sync_frame::kFilter, 1), 0));
  EXPECT_FALSE(passes_filters(eff, std::span(&sync_frame::kFilter, 1), 0));
}

struct Lockstep {
  InMemoryCanBus wire = [] {
    InMemoryCanBusConfig c;
    c.filters = {{0, 0}};
    return InMemoryCanBus(c);
  }();
  SimTimeBus bus{wire, kMs};
  void device(int value) { ASSERT_TRUE(wire.deliver(vesc::encode_status1(1, {value, 0, 0}), 7)); }
  void sync(std::uint64_t n) { ASSERT_TRUE(wire.deliver(sync_frame::encode(n), 100 + n)); }
  std::vector<RxFrame> frames() {
    std::vector<RxFrame> out;
    std::array<RxFrame, 64> rx;
    for (std::size_t n; (n = bus.receive(rx)) > 0;)
      out.insert(out.end(), rx.begin(), rx.begin() + n);
    return out;
  }
};

TEST(SimTimeBus, AFrameBelongsToThePeriodOfTheSyncAfterItAndIsStampedWithItsTime) {
  Lockstep l;
  EXPECT_FALSE(l.bus.next_period()) << "no SYNC yet";
  l.device(1);
  EXPECT_FALSE(l.bus.next_period());
  l.sync(0);
  l.device(2);  // already the next period's
  ASSERT_TRUE(l.bus.next_period());
  EXPECT_EQ(l.bus.period(), 0u);
  EXPECT_EQ(l.bus.now_ns(), 0);
  EXPECT_EQ(l.bus.sync_rx_time_ns(), 100);
  auto f = l.frames();
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(vesc::decode_status1(f[0].frame)->erpm, 1);
  EXPECT_EQ(f[0].rx_time_ns, 0);
  EXPECT_FALSE(l.bus.next_period());
  EXPECT_TRUE(l.frames().empty()) << "the held frame waits for its SYNC";
  l.device(3);
  l.sync(1);
  ASSERT_TRUE(l.bus.next_period());
  EXPECT_EQ(l.bus.now_ns(), kMs);
  f = l.frames();
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(vesc::decode_status1(f[0].frame)->erpm, 2);
  EXPECT_EQ(vesc::decode_status1(f[1].frame)->erpm, 3);
  EXPECT_EQ(f[1].rx_time_ns, kMs);
  EXPECT_EQ(l.bus.sync_counters().syncs, 2u);
  EXPECT_EQ(l.bus.sync_counters().periods_skipped, 0u);
}

TEST(SimTimeBus, RepeatedSyncsAreIgnoredAndALateControllerGoesToTheNewestPeriod) {
  Lockstep l;
  l.sync(0);
  l.sync(0);  // the simulator repeats SYNC 0 until the controller answers
  ASSERT_TRUE(l.bus.next_period());
  l.sync(0);
  EXPECT_FALSE(l.bus.next_period());
  EXPECT_EQ(l.bus.sync_counters().repeated_syncs, 2u);
  l.device(1);
  l.sync(1);
  l.device(2);
  l.sync(2);
  l.device(3);
  l.sync(3);
  l.device(4);
  ASSERT_TRUE(l.bus.next_period());
  EXPECT_EQ(l.bus.period(), 3u) << "three periods queued: act on the newest";
  EXPECT_EQ(l.bus.sync_counters().periods_skipped, 2u);
  const auto f = l.frames();
  ASSERT_EQ(f.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_EQ(f[i].rx_time_ns, static_cast<std::int64_t>(i + 1) * kMs);
  l.sync(7);
  ASSERT_TRUE(l.bus.next_period());
  EXPECT_EQ(l.bus.sync_counters().periods_skipped, 5u) << "4, 5 and 6 never came";
  ASSERT_EQ(l.frames().size(), 1u);
}

TEST(SimTimeBus, SendsGoToTheBusBelowAndFramesItCannotHoldAreCountedAsDropped) {
  Lockstep l;
  EXPECT_TRUE(l.bus.send(vesc::set_duty(1, 0.5)));
  EXPECT_EQ(l.wire.take_sent().size(), 1u);
  EXPECT_EQ(l.bus.counters().tx_frames, 1u);
  for (std::size_t i = 0; i < SimTimeBus::kCapacity + 3; ++i) l.device(static_cast<int>(i));
  l.sync(0);
  ASSERT_TRUE(l.bus.next_period());
  EXPECT_EQ(l.frames().size(), SimTimeBus::kCapacity) << "the oldest are kept";
  EXPECT_EQ(l.bus.sync_counters().frames_overflowed, 3u);
  EXPECT_EQ(l.bus.counters().kernel_drops, 3u) << "and reach the loop's drop count";
  EXPECT_EQ(l.bus.counters().rx_frames, SimTimeBus::kCapacity + 4) << "the SYNC too";
}

}  // namespace
}  // namespace balancer
