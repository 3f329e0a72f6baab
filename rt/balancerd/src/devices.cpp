#include "devices.hpp"

#include <stdexcept>

#include "balancer/config/config.hpp"
#include "balancer/drivers/can_link_info.hpp"
#include "balancer/drivers/nanoseconds.hpp"
#include "balancer/lockstep_protocol/sync_frame.hpp"
#include "balancer/rt/realtime/emergency_stop.hpp"

namespace balancer::balancerd {
namespace {

// The CAN socket's set-up: the rig's filters (and SYNC's in simulated time), once the interface
// is known to run at the devices' bitrate. A bus at another bitrate is not broken but silent:
// every device would look gone. A missing interface is refused here, as the socket would refuse
// it too.
CanBusConfig checked_bus_config(const Config& c, const Rig& rig, spdlog::logger& log) {
  const DevicesConfig& dc = c.devices;
  CanBusConfig bus_config;
  bus_config.interface = dc.can_interface;
  bus_config.bitrate_bps = dc.can_bitrate_bps;
  bus_config.reopen_thread_name = "balancerd-canup";
  bus_config.filters = rig.filters();
  if (c.rt.clock == "simulation") bus_config.filters.push_back(sync_frame::kFilter);
  const CanLinkInfo link = read_can_link_info(dc.can_interface);
  if (const auto problem = can_bitrate_problem(dc.can_interface, link, dc.can_bitrate_bps)) {
    throw std::runtime_error(*problem);
  }
  log.info("{}", can_link_summary(dc.can_interface, link));
  return bus_config;
}

EncoderSpi open_encoder_spi(const DevicesConfig& dc, bool simulated, spdlog::logger& log) {
  EncoderSpi out;
  if (dc.encoder_spi == "socket") {
    // In simulated time a reply is waited for: the wall clock does not time the simulator out.
    auto socket = std::make_unique<SocketSpi>(dc.spi_socket_path, simulated ? -1 : 500);
    out.simulator = socket.get();
    out.spi = std::move(socket);
    log.info("encoder: AS5047P over the simulator socket {}", dc.spi_socket_path);
  } else {
    SpidevConfig sc;
    sc.device = dc.spidev_device;
    sc.speed_hz = dc.spi_speed_hz;
    sc.bits_per_word = dc.spi_bits_per_word;
    out.spi = std::make_unique<LinuxSpidev>(sc);
    log.info("encoder: AS5047P on {}", sc.device);
  }
  return out;
}

std::optional<RecordingSpi> recorded(SpiDevice& spi, Recorder* recorder) {
  std::optional<RecordingSpi> out;
  if (recorder != nullptr) out.emplace(spi, *recorder);
  return out;
}

}  // namespace

FrameRecording::FrameRecording(const Config& c, const std::string& merged_yaml,
                               spdlog::logger& log) {
  if (c.rt.record.empty()) return;
  recorder = std::make_unique<Recorder>();
  RecordingHeader h;
  h.clock = c.rt.clock;
  h.interface = c.devices.can_interface;
  h.controller = c.rt.controller;
  h.commands = c.telemetry.commands_enabled;
  h.config_yaml = merged_yaml;
  try {
    writer.emplace(*recorder, c.rt.record, h);
  } catch (const RecordFileError& e) {  // a person must fix it: EX_CONFIG, no restart
    throw ConfigError({c.source + ": rt.record (or --record): " + e.what()});
  }
  log.info("recording every frame to {} (and {}{})", c.rt.record, c.rt.record, kCompanionSuffix);
}

void FrameRecording::finish(const std::string& file, spdlog::logger& log) {
  if (!writer) return;
  writer->finish();
  if (writer->write_failed()) log.error("{}: a write failed: the recording is cut short", file);
  log.info("recorded {} frames to {}, {} entries lost", writer->frames(), file,
           recorder->dropped());
}

LoopBus::LoopBus(const Config& c, const Rig& rig, Recorder* recorder, spdlog::logger& log)
    : config_(checked_bus_config(c, rig, log)), socket_(config_) {
  // From here on a crash (std::terminate, SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT) first puts
  // both motors' stop frames on the bus.
  arm_emergency_stop(socket_.fd(), rig.left().stop_command(), rig.right().stop_command());
  if (c.rt.clock == "simulation") sim_.emplace(socket_, seconds_to_ns(c.control.period_s));
  if (recorder != nullptr) recording_.emplace(unrecorded(), *recorder);
  log.info("CAN {}: {} receive filters, error mask 0x{:x}", config_.interface,
           config_.filters.size(), config_.error_mask);
}

void LoopBus::discard_queued(spdlog::logger& log) {
  if (const std::uint64_t n = socket_.discard_queued()) {
    log.info("CAN {}: {} frame(s) queued during start-up discarded (stale)", config_.interface, n);
  }
}

LoopEncoder::LoopEncoder(const DevicesConfig& dc, bool simulated, Recorder* recorder,
                         spdlog::logger& log)
    : spi_(open_encoder_spi(dc, simulated, log)),
      recording_(recorded(*spi_.spi, recorder)),
      encoder_(recording_ ? static_cast<SpiDevice&>(*recording_) : *spi_.spi) {}

Devices::Devices(const Config& c, const std::string& merged_yaml, spdlog::logger& log)
    : recording(c, merged_yaml, log),
      rig(c),
      bus(c, rig, recording.recorder.get(), log),
      encoder(c.devices, c.rt.clock == "simulation", recording.recorder.get(), log),
      // All of them, so that a command can switch live; the configured one starts.
      controllers(rig.controllers(parse_controller(c.rt.controller))) {
  log.info("controller: {}", c.rt.controller);
}

}  // namespace balancer::balancerd
