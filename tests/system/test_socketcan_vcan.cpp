// The real SocketCAN path on vcan0 (ctest label "vcan"; run through scripts/with-vcan).
// Frames are cross-checked with can-utils (cansend, candump), independently of our decoders.
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <string>
#include <thread>

#include "balancer/drivers/nanoseconds.hpp"
#include "balancer/drivers/socketcan_bus.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "receive_for.hpp"

namespace balancer {
namespace {

CanBusConfig on_vcan0(std::vector<can_filter> filters) {
  CanBusConfig c;
  c.interface = "vcan0";
  c.filters = std::move(filters);
  return c;
}

using test::receive_for;

TEST(SocketCanVcan, FramesFromCansendArriveFilteredAndTimestamped) {
  // Only VESC STATUS frames of controller 5.
  SocketCanBus bus(on_vcan0({{CAN_EFF_FLAG | 0x0905, CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_EFF_MASK}}));
  timespec before{};
  clock_gettime(CLOCK_MONOTONIC, &before);
  // cansend syntax: 8 hex digits = extended id.
  ASSERT_EQ(std::system("cansend vcan0 00000906#0102030405060708"),
            0);                                             // controller 6: filtered out
  ASSERT_EQ(std::system("cansend vcan0 123#DEADBEEF"), 0);  // standard: filtered out
  ASSERT_EQ(std::system("cansend vcan0 00000905#FFFFFC18007BFF06"), 0);
  std::array<RxFrame, 8> rx{};
  const std::size_t n = receive_for(bus, rx, std::chrono::milliseconds(500));
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(rx[0].frame.can_id, CAN_EFF_FLAG | 0x0905u);
  EXPECT_EQ(rx[0].frame.data[3], 0x18);
  const std::int64_t t0 = before.tv_sec * 1000000000LL + before.tv_nsec;
  EXPECT_GE(rx[0].rx_time_ns, t0);  // the kernel's stamp on CLOCK_MONOTONIC, after we started
  EXPECT_LT(rx[0].rx_time_ns, t0 + 5'000'000'000LL);
  EXPECT_EQ(bus.counters().rx_frames, 1u);
}

// SocketCAN stamps on CLOCK_REALTIME only; the bus maps its stamps onto CLOCK_MONOTONIC, so a
// step of the wall clock (NTP, `date -s`) between a frame's arrival and its receive moves no
// age. Steps the guest's clock back and forward by 10 s (root; only in the guest, where nothing
// else minds), and puts it back.
TEST(SocketCanVcan, AStepOfTheWallClockMovesNoStamp) {
  ASSERT_EQ(getuid(), 0u) << "clock_settime needs root";
  SocketCanBus bus(on_vcan0({{CAN_EFF_FLAG | 0x0905, CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_EFF_MASK}}));
  const auto step_wall_clock = [](std::int64_t by_ns) {
    timespec now{};
    clock_gettime(CLOCK_REALTIME, &now);
    const std::int64_t t = now.tv_sec * 1000000000LL + now.tv_nsec + by_ns;
    const timespec to{t / 1000000000LL, t % 1000000000LL};
    return clock_settime(CLOCK_REALTIME, &to) == 0;
  };
  std::array<RxFrame, 8> rx{};
  (void)bus.receive(rx);  // the bus's previous receive, the lower bound of the next stamps
  for (const std::int64_t step : {-10'000'000'000LL, 10'000'000'000LL}) {
    const std::int64_t before = clock_ns(CLOCK_MONOTONIC);
    ASSERT_EQ(std::system("cansend vcan0 00000905#FFFFFC18007BFF06"), 0);  // stamped now
    ASSERT_TRUE(step_wall_clock(step));
    const std::size_t n = receive_for(bus, rx, std::chrono::milliseconds(500));
    const std::int64_t after = clock_ns(CLOCK_MONOTONIC);
    ASSERT_TRUE(step_wall_clock(-step)) << "the clock put back";
    ASSERT_EQ(n, 1u);
    EXPECT_GE(rx[0].rx_time_ns, before - 1'000'000'000LL) << "step " << step;
    EXPECT_LE(rx[0].rx_time_ns, after) << "step " << step << ": never later than now";
    const std::int64_t age = bus.now_ns() - rx[0].rx_time_ns;
    EXPECT_GE(age, 0);
    EXPECT_LT(age, 5'000'000'000LL) << "not the step's 10 s";
  }
}

TEST(SocketCanVcan, SentFramesAreSeenByCandump) {
  SocketCanBus bus(on_vcan0({}));
  // candump -L prints "(time) vcan0 ID#DATA"; -n 1 exits after one frame.
  FILE* dump = popen("timeout 10 candump -L -n 1 vcan0", "r");
  ASSERT_NE(dump, nullptr);
  // candump needs a moment to bind, longer in an emulated guest: send until it has seen one.
  std::atomic<bool> seen{false};
  std::thread sender([&] {
    for (int i = 0; i < 50 && !seen.load(); ++i) {
      (void)bus.send(vesc::set_duty(23, -0.5));
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  std::array<char, 256> line{};
  const bool got = std::fgets(line.data(), line.size(), dump) != nullptr;
  seen = true;
  pclose(dump);
  sender.join();
  ASSERT_TRUE(got);
  // -0.5 * 100000 = -50000 = FFFF3CB0, to controller 23 = 0x17: ID 0x00000017.
  EXPECT_NE(std::string(line.data()).find("vcan0 00000017#FFFF3CB0"), std::string::npos)
      << line.data();
  EXPECT_EQ(bus.load().bits(), 120u * bus.counters().tx_frames);
}

TEST(SocketCanVcan, BatchReceiveDrainsManyFramesAndCountsKernelDrops) {
  CanBusConfig c = on_vcan0({{0, 0}});  // everything
  c.receive_buffer_bytes = 4096;        // tiny: the kernel must drop
  SocketCanBus small(c);
  SocketCanBus sender(on_vcan0({}));
  int sent = 0;
  for (int i = 0; i < 2000; ++i) sent += sender.send(vesc::set_current(1, i * 0.001)) ? 1 : 0;
  std::array<RxFrame, SocketCanBus::kMaxBatch> rx{};
  std::size_t got = 0;
  for (std::size_t n; (n = small.receive(rx)) > 0;) got += n;
  EXPECT_GT(got, 0u);
  // SO_RXQ_OVFL reports the drop count as it was when a frame was queued: the drops after the
  // last queued frame show with the next frame. One more frame brings the count up to date.
  sent += sender.send(vesc::set_current(1, 0.0)) ? 1 : 0;
  got += receive_for(small, rx, std::chrono::milliseconds(500));
  EXPECT_GT(small.counters().kernel_drops, 0u);
  // Every frame sent is either received or counted as dropped by the kernel: nothing vanishes;
  // and every send is either a frame or a counted failure.
  EXPECT_EQ(got + small.counters().kernel_drops, static_cast<std::size_t>(sent));
  EXPECT_EQ(sent + sender.counters().tx_enobufs + sender.counters().tx_eagain +
                sender.counters().tx_errors,
            2001u);
}

TEST(SocketCanVcan, FramesQueuedDuringStartUpAreDiscardedAndCountedApart) {
  CanBusConfig c = on_vcan0({{0, 0}});
  c.receive_buffer_bytes = 4096;  // tiny: a long start-up overflows it
  SocketCanBus bus(c);
  SocketCanBus sender(on_vcan0({}));
  int before = 0;
  for (int i = 0; i < 500; ++i) before += sender.send(vesc::set_current(1, 1.0)) ? 1 : 0;
  const std::uint64_t discarded = bus.discard_queued();
  EXPECT_GT(discarded, 0u);
  EXPECT_LT(discarded, static_cast<std::uint64_t>(before)) << "the tiny queue must have dropped";
  EXPECT_EQ(bus.counters().discarded_at_start, discarded);
  EXPECT_EQ(bus.counters().rx_frames, 0u);
  EXPECT_EQ(bus.load().frames(), 0u);
  // After the drain only new frames arrive; the overflow of start-up (reported with the first
  // of them) is counted apart, and every frame of start-up is accounted for.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(sender.send(vesc::set_current(1, 2.0 + i)));
  std::array<RxFrame, SocketCanBus::kMaxBatch> rx{};
  ASSERT_EQ(receive_for(bus, rx, std::chrono::milliseconds(500)), 3u);
  EXPECT_EQ(vesc::decode_current(rx[0].frame).value_or(-1.0), 2.0);  // the first new one
  EXPECT_EQ(bus.counters().rx_frames, 3u);
  EXPECT_EQ(bus.counters().kernel_drops, 0u);
  EXPECT_EQ(discarded + bus.counters().kernel_drops_at_start, static_cast<std::uint64_t>(before));
}

TEST(SocketCanVcan, MissingInterfaceIsNamed) {
  CanBusConfig c;
  c.interface = "nocan7";
  try {
    SocketCanBus bus(c);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("nocan7"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace balancer
