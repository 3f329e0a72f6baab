#pragma once
// What balancerd's loop reads and drives, opened in this order: the frame recording (--record,
// before any device), the rig, its CAN bus, its encoder. Set-up only: the loop's thread has them
// as the rig's LoopDevices.

#include <spdlog/spdlog.h>

#include <memory>
#include <optional>
#include <string>

#include "balancer/drivers/as5047p.hpp"
#include "balancer/drivers/devices_config.hpp"
#include "balancer/drivers/socketcan_bus.hpp"
#include "balancer/drivers/spi_device.hpp"
#include "balancer/rt/lockstep/sim_time_bus.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/loop/robot_config.hpp"
#include "balancer/rt/recording/record_writer.hpp"
#include "balancer/rt/recording/recording.hpp"
#include "balancer/rt/rig/rig.hpp"

namespace balancer::balancerd {

/// --record (rt.record): what the loop reads and sends, from a writer thread of its own; nothing
/// without it. Throws ConfigError naming the file it cannot write.
struct FrameRecording {
  FrameRecording(const Config& c, const std::string& merged_yaml, spdlog::logger& log);
  /// At exit: the rest of the ring, then both files closed.
  void finish(const std::string& file, spdlog::logger& log);

  std::unique_ptr<Recorder> recorder;  ///< null without --record
  std::optional<RecordWriter> writer;
};

/// The loop's CAN bus: the socket (refused at another bitrate than the devices'), the crash stop
/// armed on it, simulated time over it (rt.clock: simulation), recorded (with a recorder).
class LoopBus {
 public:
  LoopBus(const Config& c, const Rig& rig, Recorder* recorder, spdlog::logger& log);
  [[nodiscard]] CanBus& loop() noexcept {
    return recording_ ? static_cast<CanBus&>(*recording_) : unrecorded();
  }
  [[nodiscard]] SocketCanBus& socket() noexcept { return socket_; }
  /// A lockstep run's; null on the wall clock.
  [[nodiscard]] SimTimeBus* simulated() noexcept { return sim_ ? &*sim_ : nullptr; }
  /// Just before the first cycle: what was queued during start-up is stale.
  void discard_queued(spdlog::logger& log);

 private:
  [[nodiscard]] CanBus& unrecorded() noexcept {
    return sim_ ? static_cast<CanBus&>(*sim_) : socket_;
  }

  CanBusConfig config_;
  SocketCanBus socket_;
  std::optional<SimTimeBus> sim_;
  std::optional<RecordingBus> recording_;
};

/// The encoder's SPI: spidev on a robot, balancer-sim's socket (also kept) in a simulation.
struct EncoderSpi {
  std::unique_ptr<SpiDevice> spi;
  SocketSpi* simulator = nullptr;
};

/// The loop's encoder: the AS5047P on the SPI the devices section names, recorded (with a
/// recorder).
class LoopEncoder {
 public:
  LoopEncoder(const DevicesConfig& dc, bool simulated, Recorder* recorder, spdlog::logger& log);
  LoopEncoder(const LoopEncoder&) = delete;  // the encoder holds its SPI by reference
  LoopEncoder& operator=(const LoopEncoder&) = delete;
  [[nodiscard]] As5047pEncoder& encoder() noexcept { return encoder_; }
  /// balancer-sim's socket in a simulation; null on a robot.
  [[nodiscard]] const SocketSpi* simulator() const noexcept { return spi_.simulator; }

 private:
  EncoderSpi spi_;
  std::optional<RecordingSpi> recording_;
  As5047pEncoder encoder_;
};

/// All of the above, in their order, and which of the rig's controllers starts (rt.controller).
struct Devices {
  Devices(const Config& c, const std::string& merged_yaml, spdlog::logger& log);

  FrameRecording recording;
  Rig rig;
  LoopBus bus;
  LoopEncoder encoder;
  LoopControllers controllers;
};

}  // namespace balancer::balancerd
