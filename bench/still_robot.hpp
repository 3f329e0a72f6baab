#pragma once
// balancerd's loop for the benchmarks, without its devices: its rig (the real drivers, every
// controller, the given one active) on the in-memory bus, the AS5047P model behind the SPI
// interface, and each cycle what the devices of a robot standing still send: the IMU's two PGNs and
// each VESC's STATUS, STATUS_4, STATUS_5 and fault-code answer (the loop takes an answer whether or
// not it asked). The telemetry ring and the log are the caller's to drain.

#include <linux/can.h>

#include <array>
#include <cstddef>
#include <memory>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/rig/rig.hpp"
#include "balancer/sim/chip_spi.hpp"

namespace balancer::bench {

class StillRobotLoop {
 public:
  StillRobotLoop(const Config& c, ControllerKind active, const CyclicStats* timing = nullptr)
      : rig_(c), bus_(bus_config()), spi_([this] { return counts_; }), encoder_(spi_) {
    const DevicesConfig& d = c.devices;
    frames_[n_++] = j1939::encode_angular_rate(3, d.imu_source_address, {});
    frames_[n_++] = j1939::encode_acceleration(2, d.imu_source_address, {0.0, 0.0, 9.81});
    for (const std::uint8_t id : {d.left_controller_id, d.right_controller_id}) {
      frames_[n_++] = vesc::encode_status1(id, {});
      frames_[n_++] = vesc::encode_status4(id, {35.0, 30.0, 0.0, 0.0});
      frames_[n_++] = vesc::encode_status5(id, {0, 12.0});
      frames_[n_++] = vesc::encode_fault_reply(id, d.host_id, 0);
    }
    loop_ = std::make_unique<ControlLoop>(c, rig_.devices(bus_, encoder_), rig_.controllers(active),
                                          *log_, telemetry_.get(), timing);
  }

  /// One cycle at now_ns: the devices' frames received then, the loop's cycle, what it sent
  /// dropped. Realtime.
  void cycle(std::int64_t now_ns) noexcept {
    for (std::size_t i = 0; i < n_; ++i) (void)bus_.deliver(frames_[i], now_ns);
    counts_ = static_cast<std::uint16_t>(1000 + (now_ns / 1000000) % 7);  // a little noise
    bus_.set_now(now_ns);
    loop_->cycle(now_ns);
    bus_.clear_sent();
  }

  [[nodiscard]] ControlLoop& loop() noexcept { return *loop_; }
  [[nodiscard]] Telemetry& telemetry() noexcept { return *telemetry_; }
  [[nodiscard]] LogRing& log() noexcept { return *log_; }
  [[nodiscard]] std::size_t frames_per_cycle() const noexcept { return n_; }

 private:
  InMemoryCanBusConfig bus_config() const {
    InMemoryCanBusConfig bc;
    bc.filters = rig_.filters();
    return bc;
  }

  Rig rig_;
  InMemoryCanBus bus_;
  std::uint16_t counts_ = 1000;
  ChipSpi spi_;
  As5047pEncoder encoder_;
  std::unique_ptr<LogRing> log_ = std::make_unique<LogRing>();
  std::unique_ptr<Telemetry> telemetry_ = std::make_unique<Telemetry>();
  std::unique_ptr<ControlLoop> loop_;
  std::array<can_frame, 10> frames_{};
  std::size_t n_ = 0;
};

}  // namespace balancer::bench
