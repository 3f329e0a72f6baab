// balancerd: the 1 kHz balancing controller on the robot's CAN bus and SPI encoder.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <csignal>
#include <ctime>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/drivers/can_link_info.hpp"
#include "balancer/drivers/nanoseconds.hpp"
#include "balancer/drivers/socketcan_bus.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/lockstep_protocol/sync_frame.hpp"
#include "balancer/rt/balancerd/service_notifier.hpp"
#include "balancer/rt/lockstep/lockstep.hpp"
#include "balancer/rt/lockstep/sim_time_bus.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/realtime/cyclic.hpp"
#include "balancer/rt/realtime/emergency_stop.hpp"
#include "balancer/rt/realtime/exit_latch.hpp"
#include "balancer/rt/realtime/loop_thread.hpp"
#include "balancer/rt/realtime/realtime_setup.hpp"
#include "balancer/rt/recording/record_writer.hpp"
#include "balancer/rt/recording/recording.hpp"
#include "balancer/rt/rig/rig.hpp"
#include "balancer/rt/telemetry/mcap_record_thread.hpp"
#include "balancer/rt/telemetry/telemetry_publisher.hpp"
#include "exit_summary.hpp"

namespace {

constexpr int kExitConfig = 78;   // EX_CONFIG (sysexits.h): a mistake in the robot's file
std::atomic<bool> g_stop{false};  // set by SIGINT/SIGTERM (run_loop_thread), read by the loop

struct Options {
  std::vector<std::string> configs;
  std::vector<std::string> check_configs;
  bool sim_time = false;
  double wait_for_subscriber_s = 0.0;
  double duration_s = 0.0;
  std::string stats_json;
  std::string can;
  std::string spi_socket;
  std::string controller;
  std::string record;
  std::string record_mcap;
  bool commands = false;
  bool clear_latch = false;
};

// --check-config: the files as balancerd would read them, and everything designed from them (the
// controllers, the estimator), without touching a device. One line per mistake.
int check_config(const std::vector<std::string>& files) {
  try {
    const balancer::Config c = balancer::load_config(files);
    for (const balancer::ControllerKind k : balancer::kAllControllers)
      (void)balancer::make_controller(k, c.robot, c.control);
    (void)balancer::StateEstimator(c.estimation);
    if (c.telemetry.enabled && c.telemetry.dds_security)
      (void)balancer::dds::Security::from_enclave(c.telemetry.enclave);
    std::cout << c.source << ": ok\n";
    return 0;
  } catch (const balancer::ConfigError& e) {
    for (const std::string& p : e.problems()) std::cerr << p << '\n';
  } catch (const std::exception& e) {
    std::string source;
    for (const std::string& f : files) source += (source.empty() ? "" : " + ") + f;
    std::cerr << source << ": " << e.what() << '\n';
  }
  return 1;
}

// The encoder's SPI: spidev on a robot, balancer-sim's socket (also returned) in a simulation.
struct EncoderSpi {
  std::unique_ptr<balancer::SpiDevice> spi;
  balancer::SocketSpi* simulator = nullptr;
};
EncoderSpi open_encoder_spi(const balancer::DevicesConfig& dc, bool simulated,
                            spdlog::logger& log) {
  EncoderSpi out;
  if (dc.encoder_spi == "socket") {
    // In simulated time a reply is waited for: the wall clock does not time the simulator out.
    auto socket = std::make_unique<balancer::SocketSpi>(dc.spi_socket_path, simulated ? -1 : 500);
    out.simulator = socket.get();
    out.spi = std::move(socket);
    log.info("encoder: AS5047P over the simulator socket {}", dc.spi_socket_path);
  } else {
    balancer::SpidevConfig sc;
    sc.device = dc.spidev_device;
    sc.speed_hz = dc.spi_speed_hz;
    sc.bits_per_word = dc.spi_bits_per_word;
    out.spi = std::make_unique<balancer::LinuxSpidev>(sc);
    log.info("encoder: AS5047P on {}", sc.device);
  }
  return out;
}

// The command line over the robot's file, and the combinations it refuses.
void apply_command_line(const Options& o, balancer::Config& c) {
  if (!o.can.empty()) c.devices.can_interface = o.can;
  if (!o.spi_socket.empty()) {
    c.devices.encoder_spi = "socket";
    c.devices.spi_socket_path = o.spi_socket;
  }
  if (!o.controller.empty()) c.rt.controller = o.controller;
  if (!o.record.empty()) c.rt.record = o.record;
  if (o.commands) {
    if (!c.telemetry.enabled)
      throw std::runtime_error("--commands needs telemetry.enabled: true in " + c.source);
    c.telemetry.commands_enabled = true;
  }
  // Simulated time needs both the configuration and the command line, so that no installed
  // configuration can switch a robot's loop onto a simulator's clock by accident.
  const bool simulated = c.rt.clock == "simulation";
  if (simulated && !o.sim_time) {
    throw std::runtime_error("rt.clock is 'simulation' in " + c.source +
                             " but --sim-time was not given (on a robot, rt.clock must be 'wall')");
  }
  if (o.sim_time && !simulated) {
    throw std::runtime_error(
        "--sim-time needs rt.clock: simulation (give config/lockstep.yaml "
        "after the robot's file: --config ROBOT --config config/lockstep.yaml)");
  }
  if (simulated && c.devices.encoder_spi != "socket") {
    throw std::runtime_error("--sim-time: the encoder must be the simulator's (--spi-socket PATH)");
  }
  if (!o.record_mcap.empty() && !c.telemetry.enabled)
    throw std::runtime_error("--record-mcap needs telemetry.enabled: true in " + c.source);
  // Its readers would be balancerd's identity's, which may only publish the telemetry.
  if (!o.record_mcap.empty() && c.telemetry.dds_security) {
    throw balancer::ConfigError(
        {"--record-mcap: not with telemetry.security: dds in " + c.source +
         " (the daemon's identity may publish the telemetry, not read it); record with "
         "balancer-echo --mcap FILE --enclave DIR, an observer's or operator's enclave of "
         "scripts/make-keystore"});
  }
  if (o.wait_for_subscriber_s > 0.0 && !c.telemetry.enabled) {
    throw std::runtime_error("--wait-for-subscriber needs telemetry.enabled: true in " + c.source);
  }
}

int run(const Options& o, spdlog::logger& log) {
  std::string merged_yaml;  // for a recording: the configuration as it was read
  balancer::Config c = balancer::load_config(o.configs, merged_yaml);
  if (o.clear_latch) {
    const bool removed = balancer::ExitLatch::clear(c.rt.latch_file);
    std::cout << (removed ? "removed the abnormal-exit latch " : "no abnormal-exit latch at ")
              << c.rt.latch_file << '\n';
    return 0;
  }
  apply_command_line(o, c);
  const bool simulated = c.rt.clock == "simulation";
  // Every thread but the loop's (DDS, the log, systemd's notices, the CAN reopener) inherits this
  // thread's CPUs: none of them shares the loop's CPU, where it would be preempted every cycle.
  if (balancer::keep_off_cpu(c.rt.cpu))
    log.info("threads other than the loop's off CPU {}", c.rt.cpu);
  // --record: what the loop reads and sends, from a writer thread of its own (off the loop's CPU,
  // as it is created after the line above), set up before any device is opened.
  std::unique_ptr<balancer::Recorder> recorder;
  std::optional<balancer::RecordWriter> record_writer;
  if (!c.rt.record.empty()) {
    recorder = std::make_unique<balancer::Recorder>();
    balancer::RecordingHeader h;
    h.clock = c.rt.clock;
    h.interface = c.devices.can_interface;
    h.controller = c.rt.controller;
    h.commands = c.telemetry.commands_enabled;
    h.config_yaml = merged_yaml;
    try {
      record_writer.emplace(*recorder, c.rt.record, h);
    } catch (const balancer::RecordFileError& e) {  // a person must fix it: EX_CONFIG, no restart
      throw balancer::ConfigError({c.source + ": rt.record (or --record): " + e.what()});
    }
    log.info("recording every frame to {} (and {}{})", c.rt.record, c.rt.record,
             balancer::kCompanionSuffix);
  }
  const balancer::DevicesConfig& dc = c.devices;
  const std::int64_t period_ns = balancer::seconds_to_ns(c.control.period_s);

  balancer::Rig rig(c);
  balancer::CanBusConfig bus_config;
  bus_config.interface = dc.can_interface;
  bus_config.bitrate_bps = dc.can_bitrate_bps;
  bus_config.reopen_thread_name = "balancerd-canup";
  bus_config.filters = rig.filters();
  if (simulated) bus_config.filters.push_back(balancer::sync_frame::kFilter);
  // A bus at another bitrate than the devices' is not broken but silent: every device would
  // look gone. A missing interface is refused here, as the socket below would refuse it too.
  const balancer::CanLinkInfo link = balancer::read_can_link_info(dc.can_interface);
  if (const auto problem =
          balancer::can_bitrate_problem(dc.can_interface, link, dc.can_bitrate_bps)) {
    throw std::runtime_error(*problem);
  }
  log.info("{}", balancer::can_link_summary(dc.can_interface, link));
  balancer::SocketCanBus bus(bus_config);
  // From here on a crash (std::terminate, SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT) first puts
  // both motors' stop frames on the bus.
  balancer::arm_emergency_stop(bus.fd(), rig.left().stop_command(), rig.right().stop_command());
  std::optional<balancer::SimTimeBus> sim_bus;
  if (simulated) sim_bus.emplace(bus, period_ns);
  balancer::CanBus& unrecorded_bus = simulated ? static_cast<balancer::CanBus&>(*sim_bus) : bus;
  std::optional<balancer::RecordingBus> recording_bus;
  if (recorder) recording_bus.emplace(unrecorded_bus, *recorder);
  balancer::CanBus& loop_bus = recorder ? *recording_bus : unrecorded_bus;
  log.info("CAN {}: {} receive filters, error mask 0x{:x}", dc.can_interface,
           bus_config.filters.size(), bus_config.error_mask);
  // Named, not a structured binding: clang before 16 cannot capture one in a lambda.
  EncoderSpi encoder_spi = open_encoder_spi(dc, simulated, log);
  std::unique_ptr<balancer::SpiDevice>& spi = encoder_spi.spi;
  balancer::SocketSpi* const simulator = encoder_spi.simulator;
  std::optional<balancer::RecordingSpi> recording_spi;
  if (recorder) recording_spi.emplace(*spi, *recorder);
  balancer::As5047pEncoder encoder(recorder ? *recording_spi
                                            : static_cast<balancer::SpiDevice&>(*spi));
  // All of them, so that a command can switch live; the configured one starts.
  const balancer::LoopControllers lc = rig.controllers(balancer::parse_controller(c.rt.controller));
  log.info("controller: {}", c.rt.controller);

  auto timing = std::make_unique<balancer::CyclicStats>();
  auto telemetry = std::make_unique<balancer::Telemetry>();
  telemetry->simulated_clock = simulated;
  telemetry->state_decimation = c.telemetry.state_decimation;
  telemetry->diagnostics_every = std::max(
      1,
      static_cast<int>(std::lround(1.0 / (c.telemetry.diagnostics_rate_hz * c.control.period_s))));
  std::unique_ptr<balancer::TelemetryPublisher> publisher;
  balancer::LogThread::Sink sink;
  if (c.telemetry.enabled) {
    publisher =
        std::make_unique<balancer::TelemetryPublisher>(*telemetry, c.telemetry, log, simulated);
    sink = [p = publisher.get()](const balancer::LogRecord& r, const balancer::EventText& e) {
      p->publish_event(r, e);
    };
  } else {
    log.info("telemetry off (telemetry.enabled: false)");
  }
  // --record-mcap: the telemetry as its subscribers get it, by a thread of its own (non-RT).
  std::optional<balancer::McapRecordThread> mcap;
  if (!o.record_mcap.empty()) {
    try {
      mcap.emplace(*publisher, o.record_mcap, simulated);
    } catch (const std::runtime_error& e) {  // the file: a person must fix it (EX_CONFIG)
      throw balancer::ConfigError({"--record-mcap: " + std::string(e.what())});
    }
    log.info("recording the telemetry as MCAP to {}", o.record_mcap);
  }
  auto ring = std::make_unique<balancer::LogRing>();
  std::optional<balancer::LogThread> log_thread(std::in_place, *ring, log, sink);
  auto heartbeat = std::make_unique<balancer::LoopHeartbeat>();
  auto loop = std::make_unique<balancer::ControlLoop>(
      c, rig.devices(loop_bus, encoder), lc, *ring, c.telemetry.enabled ? telemetry.get() : nullptr,
      timing.get(), heartbeat.get());
  if (recorder) loop->record_to(recorder.get());
  // systemd's notifications from a thread of their own, never the loop's: a stalled loop's
  // keep-alive stops (its cycles do not move), and the stall is still reported.
  std::optional<balancer::ServiceNotifier> notifier(
      std::in_place, *heartbeat, log, simulated ? 0 : period_ns, c.rt.watchdog_progress);

  if (o.wait_for_subscriber_s > 0.0) {
    log.info("waiting up to {} s for a subscriber of {}", o.wait_for_subscriber_s,
             balancer::dds::kStateTopic);
    if (!publisher->wait_for_state_subscriber(
            std::chrono::milliseconds(std::llround(o.wait_for_subscriber_s * 1000.0)))) {
      log.warn("no subscriber of {} after {} s: starting without", balancer::dds::kStateTopic,
               o.wait_for_subscriber_s);
    }
  }
  if (const std::uint64_t n = bus.discard_queued()) {
    log.info("CAN {}: {} frame(s) queued during start-up discarded (stale)", dc.can_interface, n);
  }

  // From here until a clean end the latch exists; a run that ends any other way leaves it, and
  // the next start is disarmed.
  balancer::ExitLatch latch(c.rt.latch_file);
  if (latch.was_left()) {
    log.warn("{} exists: the last run ended abnormally; starting disarmed", latch.path());
    loop->disarm_after_abnormal_exit(simulated ? 0 : balancer::clock_ns(CLOCK_MONOTONIC));
  }
  const std::int64_t wall_start = balancer::clock_ns(CLOCK_MONOTONIC);
  const std::int64_t duration_ns = balancer::seconds_to_ns(o.duration_s);
  std::uint64_t telemetry_waits = 0;
  // The loop on a thread of its own; this one takes the signals. A loop that has not ended 0.5 s
  // after SIGTERM is stalled (starved on its CPU): this thread puts the stops on the bus.
  const auto the_loop = [&] {
    balancer::RealtimeHold held;
    try {
      held = balancer::enter_realtime(c.rt, "balancerd-rt",
                                      [&](const std::string& s) { log.info("rt: {}", s); });
    } catch (...) {
      // Refused before any command: the latch is as this run found it.
      if (!latch.was_left()) latch.release();
      throw;
    }
    if (simulated) {
      log.info("simulated time: one cycle per SYNC (id 0x{:03x}) of balancer-sim --lockstep on {}",
               balancer::sync_frame::kId, dc.can_interface);
      // Telemetry and the recording are lossless here: the loop waits while the state ring or the
      // recorder's is half full (simulated time does not pass meanwhile); the robot's loop never
      // waits: it overwrites the oldest state and counts the recording's losses.
      const bool watch_ring = c.telemetry.enabled;
      const bool gone = balancer::run_lockstep(
          *sim_bus, bus.fd(), duration_ns, g_stop, *timing, telemetry_waits,
          [&](std::int64_t t) { loop->cycle(t); },
          [&] {
            return (!watch_ring ||
                    telemetry->state.backlog() < decltype(telemetry->state)::capacity() / 2) &&
                   (!recorder || recorder->backlog() < balancer::Recorder::kCapacity / 2);
          },
          [&] { return simulator->connected(); });
      if (gone) log.info("the simulator closed its encoder socket: the simulated run is over");
      loop->stop(sim_bus->now_ns());  // always: zero duty on the bus before exit
    } else {
      balancer::run_cyclic(
          period_ns, duration_ns, g_stop, *timing, [&](std::int64_t mono) { loop->cycle(mono); },
          [&](std::int64_t mono, std::int64_t missed) { loop->note_overrun(mono, missed); });
      loop->stop(balancer::clock_ns(CLOCK_MONOTONIC));  // always: zero duty on the bus before exit
    }
  };
  balancer::run_loop_thread(g_stop, the_loop, std::chrono::milliseconds(500), [&] {
    balancer::send_emergency_stops();
    log.warn(
        "the loop has not ended 0.5 s after the stop signal (stalled): stops sent from "
        "the main thread");
  });
  const double wall_s = (balancer::clock_ns(CLOCK_MONOTONIC) - wall_start) * 1e-9;
  notifier.reset();  // STOPPING=1: the motors have their stops
  if (record_writer) {
    record_writer->finish();  // the rest of the ring, then both files closed
    if (record_writer->write_failed())
      log.error("{}: a write failed: the recording is cut short", c.rt.record);
    log.info("recorded {} frames to {}, {} entries lost", record_writer->frames(), c.rt.record,
             recorder->dropped());
  }
  log_thread.reset();  // the last records, also to the event topic
  if (publisher) publisher->stop();
  if (mcap) {
    mcap->finish();  // after the last publication: the stopping event is in the file
    if (!mcap->error().empty())
      log.error("{}: the MCAP recording is cut short: {}", o.record_mcap, mcap->error());
    log.info("recorded {} state samples to {}", mcap->recorder().topics()[0].written,
             o.record_mcap);
  }

  const nlohmann::json j = balancer::exit_summary(
      {c, wall_s, *loop, *timing, bus, encoder, rig.imu(), rig.left(), rig.right(),
       latch.was_left(), recorder.get(), record_writer ? &*record_writer : nullptr,
       mcap ? &*mcap : nullptr, o.record_mcap, sim_bus ? &*sim_bus : nullptr, telemetry_waits,
       publisher.get()});
  std::cout << j.dump(2) << std::endl;
  if (!o.stats_json.empty()) {
    std::ofstream out(o.stats_json);
    if (!out) throw std::runtime_error(o.stats_json + ": cannot write the stats file");
    out << j.dump(2) << '\n';
  }
  latch.release();  // a clean end, the last thing before exit 0: stops sent, summary written
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  balancer::block_stop_signals();  // before any thread: SIGINT/SIGTERM go to run_loop_thread()
  CLI::App app{"balancerd: real-time balancing controller (SocketCAN motors and IMU, SPI encoder)"};
  Options o;
  auto* config =
      app.add_option("--config", o.configs,
                     "robot YAML file; repeat to add overlays, later keys replacing earlier ones");
  config->check(CLI::ExistingFile);
  app.add_option("--check-config", o.check_configs,
                 "check robot YAML file(s) as --config reads them and exit: 0 when valid, else 1 "
                 "with one line per mistake; touches no device")
      ->excludes(config);
  app.add_flag("--sim-time", o.sim_time,
               "follow balancer-sim --lockstep's SYNC frames and simulated time (needs rt.clock: "
               "simulation, e.g. --config config/lockstep.yaml); never on a robot");
  app.add_option("--wait-for-subscriber", o.wait_for_subscriber_s,
                 "before the first cycle, wait up to S seconds for a subscriber of "
                 "rt/balancer/state (a recorder started first then gets the whole run)")
      ->check(CLI::PositiveNumber);
  app.add_option("--duration", o.duration_s,
                 "stop after S seconds, simulated with --sim-time (default: until SIGINT/SIGTERM)")
      ->check(CLI::PositiveNumber);
  app.add_option("--stats-json", o.stats_json, "write the exit summary to FILE");
  app.add_option("--can", o.can, "CAN interface (overrides devices.can_interface)");
  app.add_option("--spi-socket", o.spi_socket, "use balancer-sim's SPI socket instead of spidev");
  app.add_option("--controller", o.controller,
                 "lqr, pid, switching, weighted or load-lqr (overrides rt.controller)")
      ->check(CLI::IsMember(balancer::controller_names()));
  app.add_option("--record", o.record,
                 "write every frame received and sent to FILE (can-utils' log format) and "
                 "FILE.companion, for balancer-lab replay (overrides rt.record)");
  app.add_option("--record-mcap", o.record_mcap,
                 "write the telemetry balancerd publishes (state, diagnostics, events) to FILE as "
                 "MCAP with ROS 2 schemas, for Foxglove and PlotJuggler (needs telemetry)");
  app.add_flag("--commands", o.commands,
               "accept rt/balancer/command (overrides telemetry.commands.enabled)");
  app.add_flag("--clear-latch", o.clear_latch,
               "remove rt.latch_file, left by a run that ended abnormally (the next start is "
               "then armed as configured), and exit");
  CLI11_PARSE(app, argc, argv);
  if (!o.check_configs.empty()) return check_config(o.check_configs);
  if (o.configs.empty()) {
    std::cerr << "balancerd: --config is required (or --check-config)\n";
    return 2;
  }
  // The journal under systemd, else stderr: stdout carries the JSON summary.
  auto log = balancer::make_daemon_logger("balancerd");
  try {
    return run(o, *log);
  } catch (const balancer::ConfigError& e) {
    // EX_CONFIG: the unit does not restart on it (RestartPreventExitStatus=78); the file needs a
    // person, and systemctl status shows the lines.
    for (const std::string& p : e.problems()) log->error("{}", p);
    return kExitConfig;
  } catch (const std::exception& e) {
    log->error("{}", e.what());
    return 1;
  }
}
