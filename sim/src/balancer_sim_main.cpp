// balancer-sim: the robot's hardware on a (v)can bus and an SPI socket: the nonlinear model of
// the lab, two VESCs, the J1939 IMU and the AS5047P encoder. In real time (the wall clock), or in
// lockstep with the controller (--lockstep): the world steps once balancerd --sim-time answered
// the period's SYNC, never faster than real time.
#include <poll.h>
#include <sched.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <deque>
#include <fstream>
#include <iostream>
#include <optional>

#include "balancer/config/simulation_file.hpp"
#include "balancer/drivers/nanoseconds.hpp"
#include "balancer/drivers/socketcan_bus.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/lockstep_protocol/sync_frame.hpp"
#include "balancer/sim/as5047p_server.hpp"
#include "balancer/sim/lockstep_gate.hpp"
#include "balancer/sim/real_time_pacer.hpp"
#include "balancer/sim/simulated_robot.hpp"

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) {
  g_stop.store(true);
}

std::int64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

void sleep_until(std::int64_t t_ns) {
  const timespec ts{static_cast<time_t>(t_ns / 1000000000LL),
                    static_cast<long>(t_ns % 1000000000LL)};
  clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
}

struct Options {
  std::string config;
  std::string sim_config;  ///< "": simulation.yaml beside the robot's file
  std::string can;
  std::string spi_socket;
  double duration_s = 0.0;
  double initial_tilt = NAN;
  std::vector<std::string> pushes;
  std::vector<std::string> faults;
  std::string summary_json;
  std::string truth_csv;
  double max_catch_up_s = 0.01;
  bool lockstep = false;
  bool held = false;
  double lockstep_timeout_s = 5.0;
  std::optional<std::uint64_t> seed;
};

std::vector<balancer::Push> parse_pushes(const std::vector<std::string>& args) {
  std::vector<balancer::Push> out;
  for (const auto& a : args) {
    const auto colon = a.find(':');
    try {
      if (colon == std::string::npos) throw std::invalid_argument("no colon");
      std::size_t used = 0;
      const double t = std::stod(a.substr(0, colon), &used);
      if (used != colon) throw std::invalid_argument("time");
      const std::string torque = a.substr(colon + 1);
      const double n = std::stod(torque, &used);
      if (used != torque.size() || t < 0.0) throw std::invalid_argument("torque");
      out.push_back({t, n});
    } catch (const std::exception&) {
      throw std::invalid_argument("--push '" + a +
                                  "': expected T:N (seconds after release : torque in Nm)");
    }
  }
  return out;
}

// The model's state each period, numbers in their shortest exact form (two runs compare byte for
// byte). In lockstep the file holds simulated time only; on the wall clock each row also says
// when the step ran (mono_ns, CLOCK_MONOTONIC like balancerd's stamps).
class TruthLog {
 public:
  TruthLog(const std::string& path, bool wall_clock) : wall_(wall_clock) {
    if (path.empty()) return;
    out_.open(path);
    if (!out_) throw std::runtime_error(path + ": cannot write");
    out_ << "period,t_s,tilt_rad,tilt_rate_rad_s,wheel_rad,motor_rad,voltage_V"
         << (wall_ ? ",mono_ns\n" : "\n");
  }
  void row(const balancer::SimulatedRobot& w, std::int64_t mono_ns) {
    if (!out_.is_open()) return;
    const balancer::RobotState& s = w.state();
    put(w.period(), ',');
    seconds(w.time_ns());
    for (const double v : {s.tilt_rad, s.tilt_rate_rad_s, s.wheel_rad, s.motor_rad}) put(v, ',');
    if (wall_) {
      put(w.applied_V(), ',');
      put(mono_ns, '\n');
    } else {
      put(w.applied_V(), '\n');
    }
  }

 private:
  // Whole nanoseconds as exact decimal seconds: 4999000000 -> 4.999
  void seconds(std::int64_t ns) {
    char buf[40];
    int n = std::snprintf(buf, sizeof buf, "%lld.%09lld", static_cast<long long>(ns / 1000000000),
                          static_cast<long long>(ns % 1000000000));
    while (buf[n - 1] == '0') --n;
    if (buf[n - 1] == '.') --n;
    buf[n++] = ',';
    out_.write(buf, n);
  }
  template <typename V>
  void put(V v, char end) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    *r.ptr = end;
    out_.write(buf, r.ptr + 1 - buf);
  }
  bool wall_;
  std::ofstream out_;
};

// What the bus and the world share each period: commands in, device frames and the encoder out.
struct Bench {
  balancer::SocketCanBus& bus;
  balancer::As5047pServer& encoder;
  balancer::SimulatedRobot& world;
  balancer::BusLoadMeter& load;
  std::deque<can_frame> deferred{};  // commands for a VESC that already has its command this period

  /// Gives the world every frame received, in order. With one_each (a locked lockstep period),
  /// a VESC takes one command per period: a second one (balancerd's exit stops right after its
  /// last answer, say) waits for the next period. Returns the VESCs that took a command (bits).
  unsigned take_commands(bool one_each, unsigned already = 0) {
    std::array<balancer::RxFrame, balancer::CanBus::kMaxBatch> rx;
    for (std::size_t n; (n = bus.receive(rx)) > 0;) {
      for (std::size_t i = 0; i < n; ++i) {
        load.add(rx[i].frame);
        deferred.push_back(rx[i].frame);
      }
      if (n < rx.size()) break;
    }
    unsigned answered = 0;
    std::deque<can_frame> later;  // each VESC's own frames keep their order
    for (const can_frame& f : deferred) {
      if (one_each && (world.addressed(f) & (already | answered)) != 0) {
        later.push_back(f);
      } else {
        answered |= world.on_frame(f);
      }
    }
    deferred.swap(later);
    return answered;
  }
  void send(const can_frame& f) {
    if (bus.send(f)) load.add(f);
  }
  void publish_devices() {
    encoder.publish(world.encoder_counts(), world.encoder_line());
    std::array<can_frame, balancer::SimulatedRobot::kMaxFrames> frames;
    const std::size_t n = world.device_frames(frames);
    for (std::size_t i = 0; i < n; ++i) send(frames[i]);
  }
};

// What happens to the robot, logged as it happens (with its world time).
class WorldLog {
 public:
  explicit WorldLog(spdlog::logger& log) : log_(log) {}
  void after_step(const balancer::SimulatedRobot& w, double vesc_timeout_s) {
    if (!released_ && w.released_at_s() >= 0.0) {
      released_ = true;
      log_.info("[{:.3f}] motors engaged: robot released", w.released_at_s());
    }
    if (!fell_ && w.fell()) {
      fell_ = true;
      log_.warn("[{:.3f}] the robot fell (tilt {:.3f} rad)", w.time_s(), w.state().tilt_rad);
    }
    for (int i = 0; i < 2; ++i) {
      if (!timed_out_[i] && w.vesc(i).timed_out(w.time_ns())) {
        timed_out_[i] = true;
        log_.warn("[{:.3f}] VESC {}: no command for {:.2f} s: motor released (firmware timeout)",
                  w.time_s(), w.vesc(i).id(), vesc_timeout_s);
      }
    }
  }

 private:
  spdlog::logger& log_;
  bool released_ = false;
  bool fell_ = false;
  bool timed_out_[2] = {false, false};
};

struct LockstepCounts {
  std::uint64_t handshake_syncs = 0;
  std::uint64_t missed_periods = 0;
  std::uint64_t relocks = 0;
};

// Real time: one step per period of CLOCK_MONOTONIC, whatever the controller does.
void step_in_real_time(Bench& b, const Options& o, balancer::RealTimePacer& pacer, TruthLog& truth,
                       WorldLog& notes, double vesc_timeout_s) {
  truth.row(b.world, now_ns());
  while (!g_stop.load()) {
    sleep_until(pacer.next_deadline());
    const std::int64_t woke = now_ns();
    (void)pacer.on_wake(woke);  // a simulator that cannot keep up plays the robot late: counted
    if (o.duration_s > 0.0 && b.world.time_s() + 1e-9 >= o.duration_s) break;
    b.take_commands(false);
    b.world.step();
    notes.after_step(b.world, vesc_timeout_s);
    b.publish_devices();
    truth.row(b.world, woke);
  }
}

// Lockstep: period n's device frames, then SYNC(n); the world steps to n + 1 once both motors
// have their command for n (or the controller missed its chance), never faster than real time.
// Period 0 is the handshake: the world stands still and SYNC 0 alone is repeated every 10 ms
// until balancerd answers (a SYNC it threw away with its start-up backlog cannot deadlock the
// two); device frames begin with period 1.
LockstepCounts step_in_lockstep(Bench& b, const Options& o, balancer::RealTimePacer& pacer,
                                TruthLog& truth, WorldLog& notes, double vesc_timeout_s,
                                std::int64_t period_ns, spdlog::logger& log) {
  constexpr std::int64_t kSliceNs = 10000000;
  LockstepCounts n;
  balancer::LockstepGate gate(balancer::seconds_to_ns(o.lockstep_timeout_s), period_ns, kSliceNs,
                              5 * kSliceNs);
  // One wait on the bus, up to asked_ns; true if frames came.
  const auto wait = [&](std::int64_t asked_ns, std::int64_t& took_ns) {
    pollfd p{b.bus.fd(), POLLIN, 0};
    const std::int64_t before = now_ns();
    const int ready = ::poll(&p, 1, static_cast<int>((asked_ns + 999999) / 1000000));
    took_ns = now_ns() - before;
    return ready == 1;
  };
  const auto wait_for_answers = [&] {
    std::int64_t took = 0;
    gate.answered(b.take_commands(true));  // held over from the period before
    while (!g_stop.load() && !gate.complete() && !gate.expired()) {
      const std::int64_t asked = gate.next_wait_ns();
      (void)wait(asked, took);
      gate.waited(asked, took);
      gate.answered(
          b.take_commands(gate.mode() == balancer::LockstepGate::Mode::kLocked, gate.answers()));
    }
  };
  truth.row(b.world, 0);
  gate.open();
  while (!g_stop.load() && !gate.complete()) {
    b.send(balancer::sync_frame::encode(0));
    ++n.handshake_syncs;
    std::int64_t took = 0;
    (void)wait(kSliceNs, took);
    gate.answered(b.take_commands(true, gate.answers()));
  }
  if (g_stop.load()) return n;
  gate.close();
  log.info("lockstep: the controller answered SYNC 0 (sent {} times)", n.handshake_syncs);
  const auto last = static_cast<std::uint64_t>(std::llround(o.duration_s * 1e9 / period_ns));
  pacer = balancer::RealTimePacer(now_ns(), period_ns, balancer::seconds_to_ns(o.max_catch_up_s));
  while (!g_stop.load()) {
    b.world.step();
    notes.after_step(b.world, vesc_timeout_s);
    sleep_until(pacer.next_deadline());
    (void)pacer.on_wake(now_ns());
    b.publish_devices();
    truth.row(b.world, 0);
    if (o.duration_s > 0.0 && b.world.period() >= last) break;
    b.send(balancer::sync_frame::encode(b.world.period()));
    gate.open();
    wait_for_answers();
    if (g_stop.load()) break;
    const balancer::LockstepGate::Mode before = gate.mode();
    gate.close();
    if (before == balancer::LockstepGate::Mode::kLocked &&
        gate.mode() == balancer::LockstepGate::Mode::kFreeRun) {
      log.warn(
          "[{:.3f}] lockstep: no answer to SYNC {} within {} s: the world goes on in real "
          "time (missed periods counted) until the controller answers again",
          b.world.time_s(), b.world.period(), o.lockstep_timeout_s);
    }
    if (gate.mode() == balancer::LockstepGate::Mode::kSettling) {
      // Every late answer in before the next SYNC: the bus quiet for 50 ms, the world still.
      while (!g_stop.load() && gate.mode() == balancer::LockstepGate::Mode::kSettling) {
        std::int64_t took = 0;
        const bool frames = wait(kSliceNs, took);
        (void)b.take_commands(false);
        gate.settle(kSliceNs, took, frames);
      }
      ++n.relocks;  // the time the world stood still shows as a pause of the pacer
      log.info("[{:.3f}] lockstep: the controller answers again; in lockstep from SYNC {}",
               b.world.time_s(), b.world.period() + 1);
    }
  }
  n.missed_periods = gate.missed_periods();
  return n;
}

int run(const Options& o, spdlog::logger& log) {
  const balancer::SimulationSetup c = balancer::load_simulation({o.config}, o.sim_config);
  const balancer::DevicesConfig& dc = c.devices;
  const std::string iface = o.can.empty() ? dc.can_interface : o.can;
  const std::string socket_path = o.spi_socket.empty() ? dc.spi_socket_path : o.spi_socket;
  const double tilt0 = std::isnan(o.initial_tilt) ? c.simulation.initial_tilt_rad : o.initial_tilt;
  const std::uint64_t seed = o.seed.value_or(c.simulation.seed);
  if (o.lockstep) {
    // One CPU: vcan keeps one sender's frames in order only while it stays on one CPU, and a
    // period's device frames must reach the controller before its SYNC.
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(sched_getcpu(), &one);
    if (sched_setaffinity(0, sizeof one, &one) != 0)
      throw std::runtime_error("--lockstep: cannot pin the simulator to one CPU");
  }
  std::vector<balancer::Fault> faults;
  for (const std::string& f : o.faults) faults.push_back(balancer::parse_fault(f));
  balancer::SimulatedRobot world(
      balancer::simulated_robot_params(c), tilt0, parse_pushes(o.pushes), seed,
      balancer::FaultPlan(faults, balancer::seconds_to_ns(c.control.period_s)),
      o.held ? balancer::Held::kAlways : balancer::Held::kUntilDriven);
  balancer::CanBusConfig bc;
  bc.interface = iface;
  bc.bitrate_bps = dc.can_bitrate_bps;
  bc.reopen_thread_name = "sim-canup";
  for (const std::uint8_t id :
       {dc.left_controller_id, dc.right_controller_id, balancer::vesc::kBroadcastId}) {
    bc.filters.push_back({CAN_EFF_FLAG | id, CAN_EFF_FLAG | CAN_RTR_FLAG | 0x1FFF00FF});
  }
  balancer::SocketCanBus bus(bc);
  balancer::As5047pServer encoder(socket_path);
  TruthLog truth(o.truth_csv, !o.lockstep);
  log.info(
      "robot on {} (VESC {} and {}, IMU SA {}), encoder on {}; held at {:.3f} rad {}; sensor seed "
      "{}; {}",
      iface, dc.left_controller_id, dc.right_controller_id, dc.imu_source_address, socket_path,
      tilt0, o.held ? "for good (--held)" : "until the motors engage", seed,
      o.lockstep ? "lockstep with the controller (SYNC 0x080)" : "real time");

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const std::int64_t period_ns = balancer::seconds_to_ns(c.control.period_s);
  balancer::BusLoadMeter load(dc.can_bitrate_bps);
  Bench bench{bus, encoder, world, load};
  const std::int64_t start = now_ns();
  balancer::RealTimePacer pacer(start, period_ns, balancer::seconds_to_ns(o.max_catch_up_s));
  LockstepCounts lockstep;
  WorldLog notes(log);
  if (o.lockstep) {
    lockstep = step_in_lockstep(bench, o, pacer, truth, notes, c.simulation.vesc_firmware_timeout_s,
                                period_ns, log);
  } else {
    step_in_real_time(bench, o, pacer, truth, notes, c.simulation.vesc_firmware_timeout_s);
  }
  const double elapsed = (now_ns() - start) * 1e-9;
  const std::int64_t t = world.time_ns();
  nlohmann::json j;
  j["clock"] = o.lockstep ? "lockstep" : "wall";
  j["seed"] = seed;
  j["faults"] = o.faults;
  j["periods"] = world.period();
  j["world_s"] = world.time_s();
  j["wall_s"] = elapsed;
  j["max_lag_s"] = pacer.max_lag_ns() * 1e-9;
  j["late_cycles"] = pacer.late_steps();
  j["world_paused_s"] = pacer.paused_ns() * 1e-9;
  j["pauses"] = pacer.pauses();
  if (o.lockstep) {
    j["missed_periods"] = lockstep.missed_periods;
    j["relocks"] = lockstep.relocks;
    j["handshake_syncs"] = lockstep.handshake_syncs;
  }
  j["released_at_s"] = world.released_at_s();
  j["fell"] = world.fell();
  j["tilt_p2p_rad"] = world.tilt_p2p_rad();
  j["final_tilt_rad"] = world.state().tilt_rad;
  j["bus_load"] = {{iface, load.load(elapsed)}};
  j["vesc_commands"] = {world.vesc(0).commands(), world.vesc(1).commands()};
  j["vesc_timed_out"] = {world.vesc(0).timed_out(t), world.vesc(1).timed_out(t)};
  j["motors_released_at_end"] =
      !world.vesc(0).duty(t).has_value() && !world.vesc(1).duty(t).has_value();
  j["spi_messages"] = encoder.messages();
  j["can"] = {{"rx_frames", bus.counters().rx_frames},
              {"tx_frames", bus.counters().tx_frames},
              {"kernel_drops", bus.counters().kernel_drops},
              {"tx_enobufs", bus.counters().tx_enobufs}};
  std::cout << j.dump(2) << std::endl;
  if (!o.summary_json.empty()) {
    std::ofstream out(o.summary_json);
    if (!out) throw std::runtime_error(o.summary_json + ": cannot write");
    out << j.dump(2) << '\n';
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "balancer-sim: the robot's hardware (VESCs, J1939 IMU, AS5047P) on a CAN bus, in real time "
      "or in lockstep with the controller"};
  Options o;
  app.add_option("--config", o.config, "robot YAML file")->required()->check(CLI::ExistingFile);
  app.add_option("--sim-config", o.sim_config,
                 "simulation YAML file: power stage, sensors, the VESC firmware (default: "
                 "simulation.yaml beside --config)")
      ->check(CLI::ExistingFile);
  app.add_option("--can", o.can, "CAN interface (default devices.can_interface)");
  app.add_option("--spi-socket", o.spi_socket,
                 "Unix socket path of the SPI encoder (default devices.encoder.socket_path)");
  app.add_option("--duration", o.duration_s,
                 "stop after S seconds of world time (default: until SIGINT/SIGTERM)")
      ->check(CLI::PositiveNumber);
  app.add_option("--initial-tilt", o.initial_tilt,
                 "tilt (rad) the robot is held at until the motors engage");
  CLI::Option* held = app.add_flag(
      "--held", o.held,
      "hold the robot at its initial tilt for the whole run, whatever the motors do (on a stand): "
      "a test on the wall clock that must not fall when the machine stalls");
  app.add_option("--push", o.pushes,
                 "T:N, a 50 ms push of N Nm on the body T s after release (repeatable)")
      ->excludes(held);  // a held robot is never released, so no push would come
  app.add_option("--fault", o.faults,
                 "KIND[:ARG]@T[+DURATION]: a device misbehaves from T s of world time, for "
                 "DURATION s (default: to the end); repeatable. Kinds:\n" +
                     balancer::fault_kinds_help())
      ->each([](const std::string& f) { (void)balancer::parse_fault(f); });
  app.add_option("--seed", o.seed, "sensor noise seed (default simulation.seed)");
  app.add_option("--summary-json", o.summary_json, "write the exit summary to FILE");
  app.add_option("--truth-csv", o.truth_csv,
                 "write the model's state every period to FILE (period, world time; on the wall "
                 "clock also mono_ns, when the step ran, CLOCK_MONOTONIC like balancerd's stamps)");
  app.add_flag("--lockstep", o.lockstep,
               "step the world only once the controller (balancerd --sim-time) answered the "
               "period's SYNC frame (id 0x080) with both motor commands; never faster than real "
               "time");
  app.add_option("--lockstep-timeout", o.lockstep_timeout_s,
                 "with --lockstep: seconds of the simulator's own running time the controller has "
                 "to answer a period; then the world steps anyway (missed_periods)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-catch-up", o.max_catch_up_s,
                 "a lag up to S seconds is made up by stepping faster; beyond it the world stands "
                 "still for the lost time (counted as world_paused_s in the summary)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  auto log = spdlog::stderr_color_mt("balancer-sim");
  try {
    return run(o, *log);
  } catch (const std::exception& e) {
    log->error("{}", e.what());
    return 1;
  }
}
