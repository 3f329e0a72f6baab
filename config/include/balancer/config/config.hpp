#pragma once
// A robot's YAML file (config/paper-robot.yaml) -> the parameter structs of every stage.

#include <cstdint>
#include <string>
#include <vector>

#include "balancer/control/lqr.hpp"
#include "balancer/control/pid.hpp"
#include "balancer/control/robot_params.hpp"
#include "balancer/estimation/state_estimator.hpp"
#include "balancer/sim/ball_screw.hpp"
#include "balancer/sim/disturbance.hpp"
#include "balancer/sim/power_stage.hpp"
#include "balancer/sim/robot_model.hpp"
#include "balancer/sim/sensors.hpp"

namespace balancer {

struct ControlConfig {
  double period_s = 0.001;
  double voltage_limit_V = 12.0;
  LqrWeights lqr;
  PidParams pid;  ///< output limits and period filled from voltage_limit_V and period_s
  double pid_wheel_rate_gain_V_s_per_rad = 0.0;
  double backlash_u_max_V = 12.0;
  double hb_rad = 0.17;
  double mb_rad = 0.6;
};

struct SimulationConfig {
  BacklashModelKind backlash_model = BacklashModelKind::kSandwich;
  double physics_rate_hz = 20000.0;
  double duration_s = 10.0;
  double initial_tilt_rad = 0.1;
  double estimator_warmup_s = 1.0;  ///< robot held still, motors off, estimator running
  double steady_start_s = 2.0;
  double fall_tilt_rad = 1.0;
  std::uint64_t seed = 1;
  DisturbanceParams disturbance;
};

/// The robot's devices (balancerd and balancer-sim). Signs map each device's axes to the model's.
struct DevicesConfig {
  std::string can_interface = "can0";
  double can_bitrate_bps = 1e6;
  // Motors: VESC CAN, commanded by duty = u / V_battery.
  std::uint8_t left_controller_id = 1;
  std::uint8_t right_controller_id = 2;
  int left_sign = 1;    ///< +1: positive duty drives the robot forward
  int right_sign = -1;  ///< mirrored mounting
  double motor_status_timeout_s = 0.1;
  // IMU: SAE J1939 ARI + ACCS.
  std::uint8_t imu_source_address = 0x80;
  std::uint8_t imu_rate_priority = 3;
  std::uint8_t imu_accel_priority = 2;
  double imu_rate_hz = 1000.0;
  double imu_timeout_s = 0.01;
  int imu_forward_sign = 1;     ///< model x (forward) = sign * longitudinal acceleration
  int imu_up_sign = 1;          ///< model z (up the body) = sign * vertical acceleration
  int imu_pitch_rate_sign = 1;  ///< tilt rate = sign * pitch rate
  // Encoder: AS5047P on the left motor's shaft.
  std::string encoder_spi = "spidev";  ///< spidev | socket
  std::string spidev_device = "/dev/spidev0.0";
  std::uint32_t spi_speed_hz = 4000000;
  std::uint8_t spi_bits_per_word = 8;
  std::string spi_socket_path = "/run/balancer/encoder.sock";
  int encoder_sign = 1;          ///< motor angle (model, motor side) = sign * encoder angle
  int encoder_max_failures = 3;  ///< consecutive failed reads before the encoder counts as stale
  // VESC firmware behaviour the simulator plays.
  double vesc_status1_hz = 100.0;
  double vesc_status5_hz = 10.0;
  double vesc_timeout_s = 1.0;  ///< APPCONF_TIMEOUT_MSEC default
};

/// balancerd's real-time set-up.
struct RtConfig {
  std::string scheduling = "fifo";  ///< fifo (the robot) | other (a development machine, no RT)
  int priority = 80;
  int cpu = -1;  ///< -1: no affinity
  bool lock_memory = true;
  std::size_t stack_prefault_bytes = 512 * 1024;
  std::string controller = "weighted";  ///< lqr | pid | switching | weighted
  double fall_tilt_rad = 0.8;
  double estimator_warmup_s = 1.0;  ///< all devices fresh, motors at zero duty, before balancing
  double fault_resume_s = 0.1;      ///< a shorter fault while balancing resumes it, no warm-up
  /// wall: CLOCK_MONOTONIC deadlines (a robot). simulation: one cycle per SYNC of balancer-sim
  /// --lockstep, on its simulated time; balancerd also needs --sim-time for it.
  std::string clock = "wall";
};

/// balancerd's DDS telemetry and commands (rt/balancer/...).
struct TelemetryConfig {
  bool enabled = true;
  int domain_id = 0;
  std::string
      cyclone_config;        ///< Cyclone XML (relative to the file that set it); "": CYCLONEDDS_URI
  int state_decimation = 1;  ///< publish the state every Nth cycle
  double diagnostics_rate_hz = 10.0;
  /// The publisher thread: 0 SCHED_OTHER; 1..rt.priority-1 SCHED_FIFO, so that other programs on
  /// the robot cannot starve telemetry and commands (the loop still preempts it).
  int publisher_priority = 0;
  bool commands_enabled = false;  ///< accept rt/balancer/command at all
  bool start_armed = true;        ///< false: wait for an arm command before balancing
};

struct Config {
  std::string source;  ///< the file it came from, for messages
  RobotParams robot;
  PowerStageParams power;
  SensorParams sensors;
  StateEstimatorParams estimation;
  ControlConfig control;
  SimulationConfig simulation;
  DevicesConfig devices;
  RtConfig rt;
  TelemetryConfig telemetry;
};

/// Set-up. Throws std::runtime_error naming the file and the key that is missing, of the wrong
/// type, out of range or unknown (a misspelt key is an error, never silently ignored).
[[nodiscard]] Config load_config(const std::string& path);
/// Several files, each a YAML map: a later file's keys replace an earlier one's, maps merged key
/// by key (config/lockstep.yaml over a robot's file). Messages name them all ("a.yaml + b.yaml").
[[nodiscard]] Config load_config(const std::vector<std::string>& paths);
/// The same from YAML text (tests); `source` names it in messages.
[[nodiscard]] Config parse_config(const std::string& yaml_text, const std::string& source);

/// config/ball-screw.yaml -> the table's parameters (inertia and stiffness of the screw from its
/// geometry, the contact damping from its ratio). Throws like load_config.
[[nodiscard]] BallScrewParams load_ball_screw(const std::string& path);

[[nodiscard]] BacklashModelKind parse_backlash_model(const std::string& name);  ///< throws
[[nodiscard]] const char* to_string(BacklashModelKind kind) noexcept;

}  // namespace balancer
