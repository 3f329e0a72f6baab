#pragma once
// balancerd --record: everything the loop reads and sends, in the order it does, so that
// balancer-lab replay can run the same ControlLoop over it and compare its frames with these.
// The loop thread pushes fixed-size entries into a ring (rt/loop/recorder.hpp); RecordWriter
// (record_writer.hpp) writes them from a thread of its own. The entry points (a cycle, the exit
// stop, an overrun, the start disarmed) are written by ControlLoop; the device traffic by
// RecordingBus and RecordingSpi, which wrap the loop's bus and encoder SPI.

#include <linux/can.h>

#include <cstdint>
#include <span>

#include "balancer/drivers/can_bus.hpp"
#include "balancer/drivers/spi_device.hpp"
#include "balancer/rt/loop/recorder.hpp"

namespace balancer {

/// The loop's bus, recorded: every call's result goes to the recorder as it is returned.
class RecordingBus final : public CanBus {
 public:
  RecordingBus(CanBus& inner, Recorder& r) noexcept : inner_(inner), r_(r) {}
  std::size_t receive(std::span<RxFrame> out) noexcept override;
  bool send(const can_frame& f) noexcept override;
  [[nodiscard]] std::int64_t now_ns() const noexcept override;
  [[nodiscard]] const CanCounters& counters() const noexcept override { return inner_.counters(); }
  [[nodiscard]] const CanErrorState& errors() const noexcept override { return inner_.errors(); }
  [[nodiscard]] const BusLoadMeter& load() const noexcept override { return inner_.load(); }
  [[nodiscard]] bool link_up() const noexcept override { return inner_.link_up(); }

 private:
  CanBus& inner_;
  Recorder& r_;
};

/// The encoder's SPI, recorded: each transfer with what went out and what came back.
class RecordingSpi final : public SpiDevice {
 public:
  RecordingSpi(SpiDevice& inner, Recorder& r) noexcept : inner_(inner), r_(r) {}
  bool transfer(std::span<const std::uint16_t> tx, std::span<std::uint16_t> rx) noexcept override;

 private:
  SpiDevice& inner_;
  Recorder& r_;
};

}  // namespace balancer
