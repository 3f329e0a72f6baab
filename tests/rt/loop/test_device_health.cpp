// The loop's device-health step on its own (label "unit"): which devices are stale on the bus's
// clock, the drivers' own faults and heat, the fault-code poll's cycles, the encoder's failures,
// and what has never been heard from. The limits are set here, and the expected ages and bits
// worked out from them by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "balancer/rt/loop/device_health.hpp"
#include "balancer/rt/loop/heartbeat.hpp"
#include "balancer/sim/chip_spi.hpp"
#include "loop_step_devices.hpp"

namespace balancer {
namespace {

using test::kMs;

struct DeadSpi final : SpiDevice {
  bool transfer(std::span<const std::uint16_t>, std::span<std::uint16_t>) noexcept override {
    return false;
  }
};

struct Health : test::StepDevices {
  ChipSpi spi{[] { return std::uint16_t{1000}; }};
  As5047pEncoder encoder{spi};
  std::unique_ptr<DeviceHealth> health;

  Health() {
    dc.imu_timeout_s = 0.01;          // 10 ms
    dc.motor_status_timeout_s = 0.1;  // 100 ms
    dc.vesc_status4_hz = 10.0;        // temperatures: 3 periods, 300 ms
    dc.vesc_status5_hz = 20.0;        // battery: 3 periods, 150 ms
    dc.fault_poll_hz = 10.0;          // every 100 cycles at 1 kHz: answers within 300 ms
    health = std::make_unique<DeviceHealth>(dc, 0.001);
    health->read_encoder(encoder);
  }
  std::uint32_t stale(std::int64_t bus_ns, LoopState s = LoopState::kBalancing) {
    return health->stale_devices({imu, left, right}, bus, s, {bus_ns + 7, bus_ns}, log);
  }
};

TEST(DeviceHealth, EverythingJustReceivedIsFresh) {
  Health h;
  h.feed_all(1000 * kMs);
  EXPECT_EQ(h.stale(1001 * kMs), 0u);
  EXPECT_EQ(h.health->unheard_devices({h.imu, h.left, h.right}), 0u);
  EXPECT_TRUE(h.events().empty());
}

TEST(DeviceHealth, AnImuOlderThanItsTimeoutIsStaleAndLoggedWithItsAgeUntilTheLoopStops) {
  Health h;
  h.feed_all(1000 * kMs);
  EXPECT_EQ(h.stale(1010 * kMs), 0u) << "10 ms old: at its limit, not beyond";
  EXPECT_EQ(h.stale(1011 * kMs), std::uint32_t{kFaultImuStale});
  auto ev = h.events();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].event, LoopEvent::kImuStale);
  EXPECT_EQ(ev[0].a, 11000) << "its age in us";
  EXPECT_EQ(ev[0].time_ns, 1011 * kMs + 7) << "stamped with the loop's clock, not the bus's";
  h.health->stale_logged(true);  // the loop stopped for it: said once
  EXPECT_EQ(h.stale(1012 * kMs), std::uint32_t{kFaultImuStale});
  EXPECT_TRUE(h.events().empty());
  h.health->stale_logged(false);
  EXPECT_EQ(h.stale(1012 * kMs, LoopState::kWaiting), std::uint32_t{kFaultImuStale});
  EXPECT_TRUE(h.events().empty()) << "nothing logged while the loop waits for its devices";
}

TEST(DeviceHealth, AStampFromTheFutureIsNeverFresh) {
  Health h;
  h.feed_all(1000 * kMs);
  EXPECT_EQ(h.stale(999 * kMs) & kFaultImuStale, std::uint32_t{kFaultImuStale});
  EXPECT_EQ(h.stale(999 * kMs) & kFaultLeftMotorStale, std::uint32_t{kFaultLeftMotorStale});
}

TEST(DeviceHealth, EachDriversLimitsAreItsOwn) {
  Health h;
  h.feed_all(1000 * kMs);
  // STATUS 100 ms, battery 150 ms, temperature and fault answer 300 ms.
  const std::uint32_t imu = kFaultImuStale;  // 10 ms: stale throughout
  EXPECT_EQ(h.stale(1100 * kMs), imu);
  EXPECT_EQ(h.stale(1101 * kMs) & ~imu,
            std::uint32_t{kFaultLeftMotorStale | kFaultRightMotorStale});
  EXPECT_EQ(h.stale(1151 * kMs) & (kFaultLeftBattery | kFaultRightBattery),
            std::uint32_t{kFaultLeftBattery | kFaultRightBattery});
  EXPECT_EQ(h.stale(1300 * kMs) & (kFaultLeftHealthStale | kFaultRightHealthStale), 0u);
  EXPECT_EQ(h.stale(1301 * kMs) & (kFaultLeftHealthStale | kFaultRightHealthStale),
            std::uint32_t{kFaultLeftHealthStale | kFaultRightHealthStale});
}

TEST(DeviceHealth, ABatteryReadingOutsideItsRangeStopsThatSideOnly) {
  for (const double v : {8.9, 13.1, 0.0}) {
    Health h;
    h.feed_all(1000 * kMs, {.input_V = 12.0}, {.input_V = v});
    EXPECT_EQ(h.stale(1001 * kMs), std::uint32_t{kFaultRightBattery}) << v << " V";
  }
  Health h;
  h.feed_all(1000 * kMs, {.input_V = 9.0}, {.input_V = 13.0});
  EXPECT_EQ(h.stale(1001 * kMs), 0u) << "the range's ends are in it";
}

TEST(DeviceHealth, ADriversFaultCodeIsAFaultLoggedOncePerNewCode) {
  Health h;
  h.feed_all(1000 * kMs, {}, {.fault_code = 4});
  EXPECT_EQ(h.health->driver_faults({h.imu, h.left, h.right}, 5, h.log),
            std::uint32_t{kFaultRightDriver});
  EXPECT_EQ(h.health->driver_faults({h.imu, h.left, h.right}, 6, h.log),
            std::uint32_t{kFaultRightDriver});
  auto ev = h.events();
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].event, LoopEvent::kDriverFault);
  EXPECT_EQ(ev[0].a, 1) << "right";
  EXPECT_EQ(ev[0].x, 4.0);
  h.feed_all(1001 * kMs);  // the code cleared: no fault, nothing logged
  EXPECT_EQ(h.health->driver_faults({h.imu, h.left, h.right}, 7, h.log), 0u);
  EXPECT_TRUE(h.events().empty());
}

TEST(DeviceHealth, HotOrImplausiblyColdFetsAreFaults) {
  struct Case {
    double fet_C;
    std::uint32_t left_bits;
  };
  for (const Case k : {Case{80.0, 0u}, Case{80.5, kFaultLeftOverTemp}, Case{-30.0, 0u},
                       Case{-31.0, kFaultLeftTempSensor}}) {
    Health h;
    h.feed_all(1000 * kMs, {.fet_C = k.fet_C});
    EXPECT_EQ(h.health->driver_faults({h.imu, h.left, h.right}, 0, h.log), k.left_bits)
        << k.fet_C << " C";
  }
}

TEST(DeviceHealth, TheFaultPollIsDueEveryHundredthCycleFromTheFirst) {
  Health h;  // 10 Hz at 1 kHz
  std::vector<std::uint64_t> due;
  for (std::uint64_t cycle = 1; cycle <= 301; ++cycle) {
    if (h.health->fault_poll_due(cycle)) due.push_back(cycle);
  }
  EXPECT_EQ(due, (std::vector<std::uint64_t>{1, 101, 201, 301}));
}

TEST(DeviceHealth, TheEncoderIsStaleAfterItsConsecutiveFailuresAndFreshAfterOneGoodRead) {
  Health h;
  h.dc.encoder_max_failures = 3;
  h.health = std::make_unique<DeviceHealth>(h.dc, 0.001);
  h.feed_all(1000 * kMs);
  EXPECT_EQ(h.stale(1001 * kMs), std::uint32_t{kFaultEncoderStale}) << "no angle read yet";
  h.health->read_encoder(h.encoder);
  EXPECT_EQ(h.stale(1001 * kMs), 0u);
  EXPECT_NEAR(h.health->motor_angle_rad(), 1000.0 / 16384.0 * 2.0 * M_PI, 1e-12);
  DeadSpi dead;
  As5047pEncoder broken{dead};
  for (int i = 1; i <= 3; ++i) {
    h.health->read_encoder(broken);
    EXPECT_EQ(h.health->encoder_failures(), i);
    EXPECT_EQ(h.stale(1001 * kMs) != 0u, i == 3) << i << " failures";
  }
  h.health->read_encoder(h.encoder);
  EXPECT_EQ(h.health->encoder_failures(), 0);
  EXPECT_EQ(h.stale(1001 * kMs), 0u);
}

TEST(DeviceHealth, UnheardNamesEveryDeviceAndFrameNotHeardOnce) {
  test::StepDevices d;
  DeviceHealth health(d.dc, 0.001);
  EXPECT_EQ(health.unheard_devices({d.imu, d.left, d.right}), unheard::kEveryDevice);
  d.feed_imu(5);
  d.take();
  EXPECT_EQ(health.unheard_devices({d.imu, d.left, d.right}),
            unheard::kEveryDevice & ~(unheard::kImuRate | unheard::kImuAccel));
}

}  // namespace
}  // namespace balancer
