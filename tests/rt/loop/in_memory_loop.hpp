#pragma once
// balancerd's whole loop on the in-memory bus, for the tests of its cycle (test_control_loop*.cpp):
// the rig of the paper robot's file, frames delivered with the receive times the test chooses, the
// simulator's AS5047P model behind the SPI interface, time passed in.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/rig/rig.hpp"
#include "balancer/sim/chip_spi.hpp"

namespace balancer::test {

constexpr std::int64_t kMs = 1000000;

inline InMemoryCanBusConfig bus_for(const Rig& rig, int mirror_fd = -1) {
  InMemoryCanBusConfig bc;
  bc.filters = rig.filters();  // the loop's own, as balancerd's
  bc.mirror_fd = mirror_fd;
  return bc;
}

// The duty commands of one cycle, read back from the frames as a VESC would decode them.
struct Sent {
  int to_left = 0, to_right = 0, nonzero = 0;
  std::vector<double> duties;  // in bus order
};

// The loop on the rig, the in-memory bus and the chip's model.
struct InMemoryLoop {
  Config c = load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  Rig rig{c};
  InMemoryCanBus bus;
  std::uint16_t counts = 1000;  // the encoder's angle within the turn
  ChipSpi spi{[this] { return counts; }};
  As5047pEncoder encoder{spi};
  LogRing log;
  Telemetry telemetry;
  CyclicStats timing;
  LoopHeartbeat heartbeat;
  std::unique_ptr<ControlLoop> loop;
  std::int64_t now = 1000 * kMs;  // both the loop's clock and the bus's

  /// With telemetry: the loop publishes into `telemetry` and takes commands from it.
  explicit InMemoryLoop(bool with_telemetry = false, bool start_armed = true, int mirror_fd = -1)
      : bus(bus_for(rig, mirror_fd)) {
    c.rt.estimator_warmup_s = 0.05;
    c.telemetry.commands_enabled = with_telemetry;
    c.telemetry.start_armed = start_armed;
    loop = std::make_unique<ControlLoop>(
        c, rig.devices(bus, encoder), rig.controllers(ControllerKind::kWeighted), log,
        with_telemetry ? &telemetry : nullptr, &timing, &heartbeat);
    bus.set_now(now);
  }
  // What each VESC reports: its fault code (answered every cycle unless `answers` is off: the
  // loop takes an answer whether or not it asked) and its FETs' temperature (STATUS_4).
  std::array<std::uint8_t, 2> fault_codes{};
  std::array<double, 2> fet_C{35.0, 35.0};
  bool answers = true;

  /// What the devices send, received now: the IMU's two PGNs (if with_imu) and both VESCs'
  /// STATUS, STATUS_4, STATUS_5 (12 V) and fault-code answer.
  void feed(bool with_imu) { feed(with_imu, {12.0, 12.0}); }
  /// The same with each VESC's STATUS_5 input voltage (NaN: no STATUS_5 from it).
  void feed(bool with_imu, std::array<double, 2> input_V) {
    const std::uint8_t sa = c.devices.imu_source_address;
    if (with_imu) {
      ASSERT_TRUE(bus.deliver(j1939::encode_angular_rate(3, sa, {}), now));
      ASSERT_TRUE(bus.deliver(j1939::encode_acceleration(2, sa, {0.0, 0.0, 9.81}), now));
    }
    const std::uint8_t ids[2] = {c.devices.left_controller_id, c.devices.right_controller_id};
    for (int i = 0; i < 2; ++i) {
      ASSERT_TRUE(bus.deliver(vesc::encode_status1(ids[i], {}), now));
      ASSERT_TRUE(bus.deliver(vesc::encode_status4(ids[i], {fet_C[i], 30.0, 0.0, 0.0}), now));
      if (!std::isnan(input_V[i])) {
        ASSERT_TRUE(bus.deliver(vesc::encode_status5(ids[i], {0, input_V[i]}), now));
      }
      if (answers) {
        ASSERT_TRUE(
            bus.deliver(vesc::encode_fault_reply(ids[i], c.devices.host_id, fault_codes[i]), now));
      }
    }
  }
  /// One period later, one cycle.
  void cycle() {
    now += kMs;
    bus.set_now(now);
    loop->cycle(now);
  }
  /// n cycles, every device fresh, the robot still.
  void run(int n) {
    for (int i = 0; i < n; ++i) {
      feed(true);
      cycle();
    }
  }
  void warm_up() {
    for (int i = 0; i < 150 && loop->state() != LoopState::kBalancing; ++i) {
      feed(true);
      counts = static_cast<std::uint16_t>(1000 + (i % 7));
      cycle();
    }
  }
  /// Everything sent since the last call.
  Sent sent() {
    Sent s;
    for (const can_frame& f : bus.take_sent()) {
      const auto a = vesc::address_of(f);
      const auto d = vesc::decode_duty(f);
      if (!a || !d) continue;
      s.to_left += a->controller_id == c.devices.left_controller_id ? 1 : 0;
      s.to_right += a->controller_id == c.devices.right_controller_id ? 1 : 0;
      s.nonzero += *d != 0.0 ? 1 : 0;
      s.duties.push_back(*d);
    }
    return s;
  }
};

}  // namespace balancer::test
