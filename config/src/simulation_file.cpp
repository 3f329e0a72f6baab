#include "balancer/config/simulation_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>

#include "yaml_section.hpp"

namespace balancer {
namespace {

using yaml_section::Problems;
using yaml_section::Section;

PowerStageParams read_power(Section s, const Problems& problems) {
  PowerStageParams p;
  p.battery_V = s.number("battery_V", 1.0, 100.0);
  p.pwm_bits = static_cast<int>(s.integer("pwm_bits", 1, 16));
  p.adc_bits = static_cast<int>(s.integer("adc_bits", 1, 16));
  p.adc_full_scale_V = s.number("adc_full_scale_V", 1.0, 200.0);
  if (problems.none() && p.adc_full_scale_V < p.battery_V)
    s.fail_key("adc_full_scale_V", "must be >= battery_V");
  s.finish();
  return p;
}

SensorParams read_sensors(Section s) {
  SensorParams p;
  p.accel_noise_std_mps2 = s.number("accel_noise_std_mps2", 0.0, 10.0);
  p.accel_bias_x_mps2 = s.number("accel_bias_x_mps2", -5.0, 5.0);
  p.accel_bias_z_mps2 = s.number("accel_bias_z_mps2", -5.0, 5.0);
  p.accel_lsb_mps2 = s.number("accel_lsb_mps2", 1e-6, 1.0);
  p.accel_range_mps2 = s.number("accel_range_mps2", 1.0, 2000.0);
  p.gyro_noise_std_rad_s = s.number("gyro_noise_std_rad_s", 0.0, 1.0);
  p.gyro_bias_rad_s = s.number("gyro_bias_rad_s", -1.0, 1.0);
  p.gyro_lsb_rad_s = s.number("gyro_lsb_rad_s", 1e-7, 1.0);
  p.gyro_range_rad_s = s.number("gyro_range_rad_s", 0.1, 1000.0);
  p.encoder_counts_per_turn = static_cast<int>(s.integer("encoder_counts_per_turn", 1, 1 << 24));
  s.finish();
  return p;
}

SimulationConfig read_simulation(Section s, double control_period_s, const Problems& problems) {
  SimulationConfig c;
  c.backlash_model =
      parse_backlash_model(s.choice("backlash_model", {"none", "hysteresis", "sandwich"}));
  c.physics_rate_hz = s.number("physics_rate_hz", 1e3, 1e6);
  const double ratio = c.physics_rate_hz * control_period_s;
  if (problems.none() && (ratio < 10.0 - 1e-9 || std::abs(ratio - std::round(ratio)) > 1e-9)) {
    s.fail_key("physics_rate_hz", "must be a whole multiple (>= 10) of the control rate");
  }
  c.duration_s = s.number("duration_s", 0.01, 86400.0);
  c.initial_tilt_rad = s.number("initial_tilt_rad", -1.5, 1.5);
  c.estimator_warmup_s = s.number("estimator_warmup_s", 0.0, 60.0);
  c.steady_start_s = s.number("steady_start_s", 0.0, 86400.0);
  c.fall_tilt_rad = s.number("fall_tilt_rad", 0.05, 1.6);
  c.seed = static_cast<std::uint64_t>(s.integer("seed", 0, (1L << 62)));
  Section d = s.section("disturbance");
  c.disturbance.first_push_s = d.number("first_push_s", 0.0, 86400.0);
  c.disturbance.mean_interval_s = d.number("mean_interval_s", 1e-3, 86400.0);
  c.disturbance.torque_std_Nm = d.number("torque_std_Nm", 0.0, 100.0);
  c.disturbance.push_duration_s = d.number("push_duration_s", 1e-4, 10.0);
  d.finish();
  s.finish();
  return c;
}

SimulationSetup read(const Config& robot, const YAML::Node& root, const std::string& source) {
  Problems problems(source);
  Section top(root, "", problems);
  SimulationSetup c;
  static_cast<Config&>(c) = robot;
  c.simulation_source = source;
  c.power = read_power(top.section("power_stage"), problems);
  c.sensors = read_sensors(top.section("sensors"));
  c.simulation = read_simulation(top.section("simulation"), robot.control.period_s, problems);
  Section v = top.section("vesc");
  c.simulation.vesc_firmware_timeout_s = v.number("firmware_timeout_s", 0.01, 60.0);
  v.finish();
  top.finish();
  problems.throw_if_any();
  return c;
}

// `simulation.yaml` in the folder of the robot's file.
std::string default_simulation_file(const std::string& robot_file) {
  return (std::filesystem::path(robot_file).parent_path() / "simulation.yaml").string();
}

}  // namespace

SimulationSetup parse_simulation(const Config& robot, const std::string& yaml_text,
                                 const std::string& source) {
  return read(robot, yaml_section::parse_yaml(yaml_text, source), source);
}

SimulationSetup load_simulation(const std::vector<std::string>& robot_files,
                                const std::string& simulation_file) {
  const Config robot = load_config(robot_files);
  const std::string path =
      simulation_file.empty() ? default_simulation_file(robot_files.front()) : simulation_file;
  return read(robot, yaml_section::load_yaml(path, "simulation"), path);
}

SimulationSetup load_simulation(const std::string& robot_file) {
  return load_simulation({robot_file}, "");
}

SimulatedRobotParams simulated_robot_params(const SimulationSetup& s) {
  return {s.robot, s.devices, s.control.period_s, s.power, s.sensors, s.simulation};
}

}  // namespace balancer
