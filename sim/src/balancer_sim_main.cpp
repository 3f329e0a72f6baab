// balancer-sim: the robot's hardware on a (v)can bus and an SPI socket, in real time: the
// nonlinear model of the lab, two VESCs, the J1939 IMU and the AS5047P encoder.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <csignal>
#include <ctime>
#include <fstream>
#include <iostream>
#include <numbers>

#include "balancer/config/config.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/socketcan_bus.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/sim/as5047p_server.hpp"
#include "balancer/sim/real_time_pacer.hpp"
#include "balancer/sim/robot_model.hpp"
#include "balancer/sim/sensors.hpp"
#include "balancer/sim/vesc_model.hpp"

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

struct Push {
  double at_s;
  double torque_Nm;
};

struct Options {
  std::string config;
  std::string can;
  std::string spi_socket;
  double duration_s = 0.0;
  double initial_tilt = NAN;
  std::vector<std::string> pushes;
  std::string summary_json;
  std::string truth_csv;
  double max_catch_up_s = 0.01;
};

std::vector<Push> parse_pushes(const std::vector<std::string>& args) {
  std::vector<Push> out;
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

int run(const Options& o, spdlog::logger& log) {
  balancer::Config c = balancer::load_config(o.config);
  const balancer::DevicesConfig& dc = c.devices;
  const std::string iface = o.can.empty() ? dc.can_interface : o.can;
  const std::string socket_path = o.spi_socket.empty() ? dc.spi_socket_path : o.spi_socket;
  const double tilt0 = std::isnan(o.initial_tilt) ? c.simulation.initial_tilt_rad : o.initial_tilt;
  const std::vector<Push> pushes = parse_pushes(o.pushes);

  const balancer::RobotModel model(c.robot, c.simulation.backlash_model);
  balancer::SensorModel sensors(c.sensors, c.simulation.seed);
  balancer::VescModel vescs[2] = {
      {dc.left_controller_id, dc.vesc_timeout_s, dc.vesc_status1_hz, dc.vesc_status5_hz},
      {dc.right_controller_id, dc.vesc_timeout_s, dc.vesc_status1_hz, dc.vesc_status5_hz}};
  const int signs[2] = {dc.left_sign, dc.right_sign};
  balancer::CanBusConfig bc;
  bc.interface = iface;
  bc.bitrate_bps = dc.can_bitrate_bps;
  for (const std::uint8_t id :
       {dc.left_controller_id, dc.right_controller_id, balancer::vesc::kBroadcastId}) {
    bc.filters.push_back({CAN_EFF_FLAG | id, CAN_EFF_FLAG | CAN_RTR_FLAG | 0x1FFF00FF});
  }
  balancer::SocketCanBus bus(bc);
  balancer::As5047pServer encoder(socket_path);
  std::ofstream truth;
  if (!o.truth_csv.empty()) {
    truth.open(o.truth_csv);
    if (!truth) throw std::runtime_error(o.truth_csv + ": cannot write");
    truth << "t_s,tilt_rad,tilt_rate_rad_s,wheel_rad,motor_rad,voltage_V,mono_ns\n";
  }
  log.info(
      "robot on {} (VESC {} and {}, IMU SA {}), encoder on {}; held at {:.3f} rad until the motors "
      "engage",
      iface, dc.left_controller_id, dc.right_controller_id, dc.imu_source_address, socket_path,
      tilt0);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const double period = c.control.period_s;
  const int substeps = static_cast<int>(std::lround(c.simulation.physics_rate_hz * period));
  const double h = period / substeps;
  const double imu_period = 1.0 / dc.imu_rate_hz;
  balancer::RobotState s = model.rest_state(tilt0);
  std::array<balancer::RxFrame, balancer::SocketCanBus::kMaxBatch> rx;
  balancer::BusLoadMeter load(dc.can_bitrate_bps);
  const std::int64_t start = now_ns();
  balancer::RealTimePacer pacer(start, std::llround(period * 1e9),
                                std::llround(o.max_catch_up_s * 1e9));
  double next_imu = 0.0;
  double released_at = -1.0;
  bool fell = false;
  bool timeout_logged = false;
  double tilt_min = 0.0, tilt_max = 0.0;
  bool tilt_seen = false;
  std::uint64_t sim_cycles = 0;
  double t = 0.0;
  double last_V = 0.0;
  while (!g_stop.load()) {
    const std::int64_t deadline = pacer.next_deadline();
    timespec ts{static_cast<time_t>(deadline / 1000000000LL),
                static_cast<long>(deadline % 1000000000LL)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    const std::int64_t woke = now_ns();
    // A simulator that cannot keep up plays the robot late: measured, reported, never hidden.
    t = pacer.on_wake(woke);
    if (o.duration_s > 0.0 && t > o.duration_s) break;
    ++sim_cycles;
    for (std::size_t n; (n = bus.receive(rx)) > 0;) {
      for (std::size_t i = 0; i < n; ++i) {
        load.add(rx[i].frame);
        for (auto& v : vescs) v.on_frame(rx[i].frame, t);
      }
      if (n < rx.size()) break;
    }
    // The bridges: duty * battery, or released (coasting).
    double volts = 0.0;
    int driven = 0;
    for (int i = 0; i < 2; ++i) {
      if (const auto d = vescs[i].duty(t)) {
        volts += signs[i] * *d * c.power.battery_V;
        ++driven;
      }
      if (vescs[i].timed_out(t) && !timeout_logged) {
        log.warn("[{:.3f}] VESC {}: no command for {:.2f} s: motor released (firmware timeout)", t,
                 vescs[i].id(), dc.vesc_timeout_s);
        timeout_logged = true;
      }
    }
    volts = driven ? volts / 2.0 : 0.0;  // the planar model: both drives alike, their mean
    if (released_at < 0.0 && driven > 0) {
      released_at = t;
      log.info("[{:.3f}] motors engaged: robot released", t);
    }
    const bool free = released_at >= 0.0 && !fell;
    balancer::RobotInput u{volts, 0.0, driven == 0};
    if (free) {
      const double since = t - released_at;
      for (const Push& p : pushes) {
        if (since >= p.at_s && since < p.at_s + 0.05) u.disturbance_Nm += p.torque_Nm;
      }
      for (int j = 0; j < substeps; ++j) model.step(s, u, h);
      if (std::abs(s.tilt_rad) > c.simulation.fall_tilt_rad) {
        fell = true;
        log.warn("[{:.3f}] the robot fell (tilt {:.3f} rad)", t, s.tilt_rad);
      }
      if (since >= 2.0) {
        if (!tilt_seen) tilt_min = tilt_max = s.tilt_rad;
        tilt_seen = true;
        tilt_min = std::min(tilt_min, s.tilt_rad);
        tilt_max = std::max(tilt_max, s.tilt_rad);
      }
    }
    last_V = volts;
    const double angle = dc.encoder_sign * s.motor_rad;
    const double turns = angle / (2.0 * std::numbers::pi);
    encoder.publish(static_cast<std::uint16_t>(
        static_cast<std::int64_t>(std::floor((turns - std::floor(turns)) * 16384.0)) & 0x3FFF));
    if (t >= next_imu) {
      next_imu += imu_period;
      const balancer::RobotAccelerations a =
          free ? model.accelerations(s, u) : balancer::RobotAccelerations{};
      const balancer::Measurements m = sensors.sample(s, a, c.robot);
      balancer::j1939::AngularRate r;
      r.pitch_rad_s = dc.imu_pitch_rate_sign * m.gyro_rad_s;
      balancer::j1939::Acceleration acc{0.0, dc.imu_forward_sign * m.accel_x_mps2,
                                        dc.imu_up_sign * m.accel_z_mps2};
      for (const can_frame& f :
           {balancer::j1939::encode_angular_rate(dc.imu_rate_priority, dc.imu_source_address, r),
            balancer::j1939::encode_acceleration(dc.imu_accel_priority, dc.imu_source_address,
                                                 acc)}) {
        if (bus.send(f)) load.add(f);
      }
    }
    for (int i = 0; i < 2; ++i) {
      const auto due = vescs[i].due(t);
      const double motor_rpm = signs[i] * s.motor_rate_rad_s * 60.0 / (2.0 * std::numbers::pi);
      if (due.status1) {
        const can_frame f = balancer::vesc::encode_status1(
            vescs[i].id(), {static_cast<std::int32_t>(motor_rpm), signs[i] * s.current_A,
                            vescs[i].duty(t).value_or(0.0)});
        if (bus.send(f)) load.add(f);
      }
      if (due.status5) {
        const auto tacho =
            static_cast<std::int32_t>(signs[i] * s.motor_rad / (2.0 * std::numbers::pi) * 6.0);
        const can_frame f =
            balancer::vesc::encode_status5(vescs[i].id(), {tacho, c.power.battery_V});
        if (bus.send(f)) load.add(f);
      }
    }
    if (truth.is_open()) {
      truth << t << ',' << s.tilt_rad << ',' << s.tilt_rate_rad_s << ',' << s.wheel_rad << ','
            << s.motor_rad << ',' << last_V << ',' << woke << '\n';
    }
  }
  const double elapsed = (now_ns() - start) * 1e-9;
  nlohmann::json j;
  j["sim_cycles"] = sim_cycles;
  j["max_lag_s"] = pacer.max_lag_ns() * 1e-9;
  j["late_cycles"] = pacer.late_steps();
  j["world_paused_s"] = pacer.paused_ns() * 1e-9;
  j["pauses"] = pacer.pauses();
  j["released_at_s"] = released_at;
  j["fell"] = fell;
  j["tilt_p2p_rad"] = tilt_seen ? tilt_max - tilt_min : 0.0;
  j["final_tilt_rad"] = s.tilt_rad;
  j["bus_load"] = {{iface, load.load(elapsed)}};
  j["vesc_commands"] = {vescs[0].commands(), vescs[1].commands()};
  j["motors_released_at_end"] = !vescs[0].duty(t).has_value() && !vescs[1].duty(t).has_value();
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
      "balancer-sim: the robot's hardware (VESCs, J1939 IMU, AS5047P) on a CAN bus, in real time"};
  Options o;
  app.add_option("--config", o.config, "robot YAML file")->required()->check(CLI::ExistingFile);
  app.add_option("--can", o.can, "CAN interface (default devices.can_interface)");
  app.add_option("--spi-socket", o.spi_socket,
                 "Unix socket path of the SPI encoder (default devices.encoder.socket_path)");
  app.add_option("--duration", o.duration_s, "stop after S seconds (default: until SIGINT/SIGTERM)")
      ->check(CLI::PositiveNumber);
  app.add_option("--initial-tilt", o.initial_tilt,
                 "tilt (rad) the robot is held at until the motors engage");
  app.add_option("--push", o.pushes,
                 "T:N, a 50 ms push of N Nm on the body T s after release (repeatable)");
  app.add_option("--summary-json", o.summary_json, "write the exit summary to FILE");
  app.add_option("--truth-csv", o.truth_csv,
                 "write the model's state every millisecond to FILE (mono_ns: when that step ran, "
                 "CLOCK_MONOTONIC like balancerd's stamps)");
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
