#include "balancer/config/simulation_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <numbers>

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

namespace {

BallScrewParams read_ball_screw(const YAML::Node& root, const std::string& source) {
  Problems problems(source);
  Section top(root, "", problems);
  BallScrewParams p;
  Section m = top.section("motor");
  p.resistance_ohm = m.number("resistance_ohm", 1e-3, 1e3);
  p.inductance_H = m.number("inductance_H", 1e-7, 1.0);
  p.torque_constant_Nm_per_A = m.number("torque_constant_Nm_per_A", 1e-4, 10.0);
  p.back_emf_V_s_per_rad = m.number("back_emf_V_s_per_rad", 1e-4, 10.0);
  p.rotor_inertia_kgm2 = m.number("rotor_inertia_kgm2", 1e-9, 1.0);
  p.motor_viscous_Nm_s_per_rad = m.number("viscous_Nm_s_per_rad", 0.0, 1.0);
  p.supply_V = m.number("supply_V", 1.0, 1000.0);
  m.finish();
  Section sc = top.section("screw");
  p.lead_m = sc.number("lead_m", 1e-4, 0.1);
  const double d = sc.number("diameter_m", 1e-3, 0.5);
  const double len = sc.number("length_m", 1e-2, 10.0);
  const double rho = sc.number("density_kg_per_m3", 100.0, 25000.0);
  const double e = sc.number("youngs_modulus_Pa", 1e8, 1e12);
  const double zeta = sc.number("contact_damping_ratio", 0.0, 10.0);
  p.backlash_m = sc.number("backlash_m", 0.0, 1e-2);
  sc.finish();
  const double area = std::numbers::pi * d * d / 4.0;
  const double screw_mass = rho * area * len;
  p.screw_inertia_kgm2 = 0.5 * screw_mass * (d / 2.0) * (d / 2.0);
  p.axial_stiffness_N_per_m = e * area / len;
  Section t = top.section("table");
  p.table_mass_kg = t.number("mass_kg", 1e-3, 1e4);
  p.table_viscous_N_s_per_m = t.number("viscous_N_s_per_m", 0.0, 1e6);
  t.finish();
  // Contact damping from the ratio of the nut-table mode: motor side reflected to the table.
  const double to_rot = 2.0 * std::numbers::pi / p.lead_m;
  const double m_motor = (p.rotor_inertia_kgm2 + p.screw_inertia_kgm2) * to_rot * to_rot;
  const double m_reduced = m_motor * p.table_mass_kg / (m_motor + p.table_mass_kg);
  p.contact_damping_N_s_per_m = 2.0 * zeta * std::sqrt(p.axial_stiffness_N_per_m * m_reduced);
  Section me = top.section("measurement");
  p.period_s = me.number("period_s", 1e-6, 0.1);
  p.substeps = static_cast<int>(me.integer("substeps", 1, 10000));
  p.encoder_resolution_m = me.number("scale_resolution_m", 0.0, 1e-3);
  p.noise_std_m = me.number("noise_std_m", 0.0, 1e-3);
  me.finish();
  top.finish();
  problems.throw_if_any();
  return p;
}

}  // namespace

BallScrewParams load_ball_screw(const std::string& path) {
  return read_ball_screw(yaml_section::load_yaml(path, "ball-screw"), path);
}

BallScrewParams parse_ball_screw(const std::string& yaml_text, const std::string& source) {
  return read_ball_screw(yaml_section::parse_yaml(yaml_text, source), source);
}

}  // namespace balancer
