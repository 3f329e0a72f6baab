// balancerd: the 1 kHz balancing controller on the robot's CAN bus and SPI encoder.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <ctime>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/drivers/nanoseconds.hpp"
#include "balancer/rt/balancerd/service_notifier.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/realtime/emergency_stop.hpp"
#include "balancer/rt/realtime/exit_latch.hpp"
#include "balancer/rt/realtime/loop_thread.hpp"
#include "balancer/rt/realtime/realtime_setup.hpp"
#include "balancer/rt/telemetry/telemetry_publisher.hpp"
#include "devices.hpp"
#include "exit_summary.hpp"
#include "loop_side.hpp"

namespace {

using balancer::balancerd::Devices;
using balancer::balancerd::LoopSide;
using balancer::balancerd::LoopThreadParts;
using balancer::balancerd::run_the_loop;
using balancer::balancerd::TelemetrySide;
using balancer::balancerd::wait_for_subscriber;

constexpr int kExitConfig = 78;   // EX_CONFIG (sysexits.h): a mistake in the robot's file
std::atomic<bool> g_stop{false};  // set by a stop signal (run_loop_thread), read by the loop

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

// --clear-latch: the operator's command, and nothing else.
int clear_latch(const std::string& file) {
  const bool removed = balancer::ExitLatch::clear(file);
  std::cout << (removed ? "removed the abnormal-exit latch " : "no abnormal-exit latch at ") << file
            << '\n';
  return 0;
}

// The exit summary on stdout, and in --stats-json's file.
void write_summary(const nlohmann::json& j, const std::string& stats_json) {
  std::cout << j.dump(2) << std::endl;
  if (stats_json.empty()) return;
  std::ofstream out(stats_json);
  if (!out) throw std::runtime_error(stats_json + ": cannot write the stats file");
  out << j.dump(2) << '\n';
}

// The daemon from its configuration: the devices, the threads, the loop, and the shutdown order.
int serve(const Options& o, const balancer::Config& c, const std::string& merged_yaml,
          spdlog::logger& log) {
  // Every thread but the loop's (DDS, the log, systemd's notices, the CAN reopener) inherits this
  // thread's CPUs: none of them shares the loop's CPU, where it would be preempted every cycle.
  if (balancer::keep_off_cpu(c.rt.cpu))
    log.info("threads other than the loop's off CPU {}", c.rt.cpu);
  Devices d(c, merged_yaml, log);  // --record's writer thread first, before any device is opened
  TelemetrySide telemetry(c, o.record_mcap, log);
  LoopSide side(c, d, telemetry, log);
  balancer::ControlLoop& loop = *side.loop;
  wait_for_subscriber(telemetry, o.wait_for_subscriber_s, log);
  d.bus.discard_queued(log);

  // From here until a clean end the latch exists; a run that ends any other way leaves it, and
  // the next start is disarmed.
  balancer::ExitLatch latch(c.rt.latch_file);
  if (latch.was_left()) {
    log.warn("{} exists: the last run ended abnormally; starting disarmed", latch.path());
    loop.disarm_after_abnormal_exit(d.bus.simulated() ? 0 : balancer::clock_ns(CLOCK_MONOTONIC));
  }
  const std::int64_t wall_start = balancer::clock_ns(CLOCK_MONOTONIC);
  std::uint64_t telemetry_waits = 0;
  const LoopThreadParts parts{.c = c,
                              .loop = loop,
                              .devices = d,
                              .telemetry = telemetry,
                              .latch = latch,
                              .stop = g_stop,
                              .duration_ns = balancer::seconds_to_ns(o.duration_s),
                              .telemetry_waits = telemetry_waits,
                              .log = log};
  // The loop on a thread of its own; this one takes the signals. A loop that has not ended 0.5 s
  // after a stop signal is stalled (starved on its CPU): this thread puts the stops on the bus.
  balancer::run_loop_thread(
      g_stop, [&] { run_the_loop(parts); }, std::chrono::milliseconds(500),
      [&] {
        balancer::send_emergency_stops();
        log.warn(
            "the loop has not ended 0.5 s after the stop signal (stalled): stops sent from "
            "the main thread");
      });
  const double wall_s = (balancer::clock_ns(CLOCK_MONOTONIC) - wall_start) * 1e-9;
  side.notifier.reset();  // STOPPING=1: the motors have their stops
  d.recording.finish(c.rt.record, log);
  side.log_thread.reset();  // the last records, also to the event topic
  if (telemetry.publisher) telemetry.publisher->stop();
  telemetry.finish_mcap(o.record_mcap, log);

  write_summary(
      balancer::exit_summary({c, wall_s, loop, *telemetry.timing, d.bus.socket(),
                              d.encoder.encoder(), d.rig.imu(), d.rig.left(), d.rig.right(),
                              latch.was_left(), d.recording.recorder.get(),
                              d.recording.writer ? &*d.recording.writer : nullptr,
                              telemetry.mcap ? &*telemetry.mcap : nullptr, o.record_mcap,
                              d.bus.simulated(), telemetry_waits, telemetry.publisher.get()}),
      o.stats_json);
  latch.release();  // a clean end, the last thing before exit 0: stops sent, summary written
  return 0;
}

int run(const Options& o, spdlog::logger& log) {
  std::string merged_yaml;  // for a recording: the configuration as it was read
  balancer::Config c = balancer::load_config(o.configs, merged_yaml);
  if (o.clear_latch) return clear_latch(c.rt.latch_file);
  apply_command_line(o, c);
  return serve(o, c, merged_yaml, log);
}

}  // namespace

int main(int argc, char** argv) {
  balancer::block_stop_signals();  // before any thread: the stop signals go to run_loop_thread()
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
                 "stop after S seconds, simulated with --sim-time (default: until a stop signal: "
                 "SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2)")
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
