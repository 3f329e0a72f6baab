// The simulated clock that splits a bus into periods at each SYNC (balancerd --sim-time), on the
// in-memory bus.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <vector>

#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/lockstep_protocol/sync_frame.hpp"
#include "balancer/rt/lockstep/sim_time_bus.hpp"

namespace balancer {
namespace {

constexpr std::int64_t kMs = 1000000;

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
