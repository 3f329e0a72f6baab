#include "balancer/config/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <set>
#include <stdexcept>

namespace balancer {
namespace {

// A map of the file that remembers which keys were read, so unknown ones are reported.
class Section {
 public:
  Section(YAML::Node node, std::string path, const std::string& source)
      : node_(std::move(node)), path_(std::move(path)), source_(source) {
    if (!node_.IsMap()) fail(path_.empty() ? "the file must be a YAML map" : "must be a map");
  }

  double number(const std::string& key) {
    const YAML::Node v = get(key);
    try {
      const double x = v.as<double>();
      if (!std::isfinite(x)) fail_key(key, "must be a finite number");
      return x;
    } catch (const YAML::Exception&) {
      fail_key(key, "must be a number, got '" + v.as<std::string>("?") + "'");
    }
  }
  double positive(const std::string& key) {
    const double x = number(key);
    if (!(x > 0.0)) fail_key(key, "must be > 0, got " + std::to_string(x));
    return x;
  }
  double non_negative(const std::string& key) {
    const double x = number(key);
    if (x < 0.0) fail_key(key, "must be >= 0, got " + std::to_string(x));
    return x;
  }
  long integer(const std::string& key, long min, long max) {
    const YAML::Node v = get(key);
    long x = 0;
    try {
      x = v.as<long>();
    } catch (const YAML::Exception&) {
      fail_key(key, "must be an integer, got '" + v.as<std::string>("?") + "'");
    }
    if (x < min || x > max) {
      fail_key(key, "must be within " + std::to_string(min) + ".." + std::to_string(max));
    }
    return x;
  }
  std::string text(const std::string& key) { return get(key).as<std::string>(); }
  bool boolean(const std::string& key) {
    const std::string v = text(key);
    if (v != "true" && v != "false") fail_key(key, "must be true or false, got '" + v + "'");
    return v == "true";
  }
  Section section(const std::string& key) { return Section(get(key), name(key), source_); }

  /// Every key of the map must have been read.
  void finish() const {
    for (const auto& kv : node_) {
      const auto key = kv.first.as<std::string>();
      if (!used_.contains(key))
        fail_key(key, "unknown key (misspelt, or not used by this version)");
    }
  }

  [[noreturn]] void fail_key(const std::string& key, const std::string& what) const {
    throw std::runtime_error(source_ + ": " + name(key) + ": " + what);
  }

 private:
  YAML::Node get(const std::string& key) {
    used_.insert(key);
    YAML::Node v = node_[key];
    if (!v.IsDefined() || v.IsNull()) fail_key(key, "missing");
    return v;
  }
  std::string name(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error(source_ + ": " + (path_.empty() ? "" : path_ + ": ") + what);
  }

  YAML::Node node_;
  std::string path_;
  const std::string& source_;
  std::set<std::string> used_;
};

RobotParams read_robot(Section s) {
  RobotParams r;
  r.body_mass_kg = s.positive("body_mass_kg");
  r.com_height_m = s.positive("com_height_m");
  r.body_inertia_kgm2 = s.non_negative("body_inertia_kgm2");
  r.wheel_mass_kg = s.non_negative("wheel_mass_kg");
  r.wheel_radius_m = s.positive("wheel_radius_m");
  r.wheel_inertia_kgm2 = s.non_negative("wheel_inertia_kgm2");
  r.motor_count = static_cast<int>(s.integer("motor_count", 1, 16));
  r.armature_resistance_ohm = s.positive("armature_resistance_ohm");
  r.armature_inductance_H = s.non_negative("armature_inductance_H");
  r.back_emf_V_s_per_rad = s.positive("back_emf_V_s_per_rad");
  r.torque_constant_Nm_per_A = s.positive("torque_constant_Nm_per_A");
  r.viscous_friction_Nm_s_per_rad = s.non_negative("viscous_friction_Nm_s_per_rad");
  r.rotor_inertia_at_wheel_kgm2 = s.positive("rotor_inertia_at_wheel_kgm2");
  r.gear_ratio = s.positive("gear_ratio");
  r.backlash_gap_motor_rad = s.positive("backlash_gap_motor_rad");
  r.shaft_stiffness_Nm_per_rad = s.positive("shaft_stiffness_Nm_per_rad");
  r.shaft_damping_Nm_s_per_rad = s.positive("shaft_damping_Nm_s_per_rad");
  r.gravity_mps2 = s.positive("gravity_mps2");
  s.finish();
  return r;
}

PowerStageParams read_power(Section s) {
  PowerStageParams p;
  p.battery_V = s.positive("battery_V");
  p.pwm_bits = static_cast<int>(s.integer("pwm_bits", 1, 16));
  p.adc_bits = static_cast<int>(s.integer("adc_bits", 1, 16));
  p.adc_full_scale_V = s.positive("adc_full_scale_V");
  if (p.adc_full_scale_V < p.battery_V) s.fail_key("adc_full_scale_V", "must be >= battery_V");
  s.finish();
  return p;
}

SensorParams read_sensors(Section s) {
  SensorParams p;
  p.imu_height_m = s.number("imu_height_m");
  p.accel_noise_std_mps2 = s.non_negative("accel_noise_std_mps2");
  p.accel_bias_x_mps2 = s.number("accel_bias_x_mps2");
  p.accel_bias_z_mps2 = s.number("accel_bias_z_mps2");
  p.accel_lsb_mps2 = s.positive("accel_lsb_mps2");
  p.accel_range_mps2 = s.positive("accel_range_mps2");
  p.gyro_noise_std_rad_s = s.non_negative("gyro_noise_std_rad_s");
  p.gyro_bias_rad_s = s.number("gyro_bias_rad_s");
  p.gyro_lsb_rad_s = s.positive("gyro_lsb_rad_s");
  p.gyro_range_rad_s = s.positive("gyro_range_rad_s");
  p.encoder_counts_per_turn = static_cast<int>(s.integer("encoder_counts_per_turn", 1, 1 << 24));
  s.finish();
  return p;
}

StateEstimatorParams read_estimation(Section s, const RobotParams& robot, double period_s) {
  StateEstimatorParams p;
  p.period_s = period_s;
  p.gear_ratio = robot.gear_ratio;
  const std::string filter = s.text("tilt_filter");
  if (filter == "kalman") {
    p.tilt_filter = TiltFilterKind::kKalman;
  } else if (filter == "complementary") {
    p.tilt_filter = TiltFilterKind::kComplementary;
  } else {
    s.fail_key("tilt_filter", "must be 'kalman' or 'complementary', got '" + filter + "'");
  }
  Section k = s.section("kalman");
  p.kalman.period_s = period_s;
  p.kalman.gyro_noise_rad_s = k.positive("gyro_noise_rad_s");
  p.kalman.bias_random_walk_rad_s2 = k.positive("bias_random_walk_rad_s2");
  p.kalman.accel_tilt_noise_rad = k.positive("accel_tilt_noise_rad");
  p.kalman.initial_bias_std_rad_s = k.positive("initial_bias_std_rad_s");
  p.kalman.accel_gate_mps2 = k.non_negative("accel_gate_mps2");
  p.kalman.gravity_mps2 = robot.gravity_mps2;
  k.finish();
  p.complementary_time_constant_s = s.positive("complementary_time_constant_s");
  p.encoder_bandwidth_rad_s = s.positive("encoder_bandwidth_rad_s");
  if (p.encoder_bandwidth_rad_s * period_s > 0.5) {
    s.fail_key("encoder_bandwidth_rad_s", "must be <= 0.5 / control.period_s");
  }
  p.backlash.gap_rad = robot.backlash_gap_motor_rad;
  p.motion_compensation_filter_s = s.non_negative("motion_compensation_filter_s");
  p.wheel_radius_m = robot.wheel_radius_m;
  p.backlash.reversal_hysteresis_rad = s.positive("backlash_reversal_hysteresis_rad");
  if (!(p.backlash.reversal_hysteresis_rad < p.backlash.gap_rad)) {
    s.fail_key("backlash_reversal_hysteresis_rad",
               "must be smaller than the gap (robot.backlash_gap_motor_rad)");
  }
  s.finish();
  return p;
}

ControlConfig read_control(Section s) {
  ControlConfig c;
  c.period_s = s.positive("period_s");
  c.voltage_limit_V = s.positive("voltage_limit_V");
  Section l = s.section("lqr");
  c.lqr.state_weights << l.non_negative("tilt_weight"), l.non_negative("tilt_rate_weight"),
      l.non_negative("wheel_weight"), l.non_negative("wheel_rate_weight");
  c.lqr.input_weight = l.positive("voltage_weight");
  l.finish();
  Section p = s.section("pid");
  c.pid.kp = p.number("kp_V_per_rad");
  c.pid.ki = p.number("ki_V_per_rad_s");
  c.pid.kd = p.number("kd_V_s_per_rad");
  c.pid.derivative_filter_s = p.non_negative("derivative_filter_s");
  c.pid_wheel_rate_gain_V_s_per_rad = p.number("wheel_rate_gain_V_s_per_rad");
  c.pid.output_min = -c.voltage_limit_V;
  c.pid.output_max = c.voltage_limit_V;
  c.pid.period_s = c.period_s;
  p.finish();
  Section b = s.section("backlash");
  c.backlash_u_max_V = b.positive("u_max_V");
  b.finish();
  Section w = s.section("weighting");
  c.hb_rad = w.non_negative("hb_rad");
  c.mb_rad = w.positive("mb_rad");
  if (!(c.hb_rad < c.mb_rad)) w.fail_key("hb_rad", "must be < mb_rad");
  w.finish();
  s.finish();
  return c;
}

SimulationConfig read_simulation(Section s, double control_period_s) {
  SimulationConfig c;
  c.backlash_model = [&] {
    const std::string name = s.text("backlash_model");
    try {
      return parse_backlash_model(name);
    } catch (const std::invalid_argument& e) {
      s.fail_key("backlash_model", e.what());
    }
  }();
  c.physics_rate_hz = s.positive("physics_rate_hz");
  const double ratio = c.physics_rate_hz * control_period_s;
  if (ratio < 10.0 - 1e-9 || std::abs(ratio - std::round(ratio)) > 1e-9) {
    s.fail_key("physics_rate_hz", "must be a whole multiple (>= 10) of the control rate");
  }
  c.duration_s = s.positive("duration_s");
  c.initial_tilt_rad = s.number("initial_tilt_rad");
  c.estimator_warmup_s = s.non_negative("estimator_warmup_s");
  c.steady_start_s = s.non_negative("steady_start_s");
  c.fall_tilt_rad = s.positive("fall_tilt_rad");
  c.seed = static_cast<std::uint64_t>(s.integer("seed", 0, (1L << 62)));
  Section d = s.section("disturbance");
  c.disturbance.first_push_s = d.non_negative("first_push_s");
  c.disturbance.mean_interval_s = d.positive("mean_interval_s");
  c.disturbance.torque_std_Nm = d.non_negative("torque_std_Nm");
  c.disturbance.push_duration_s = d.positive("push_duration_s");
  d.finish();
  s.finish();
  return c;
}

int sign(Section& s, const std::string& key) {
  const long v = s.integer(key, -1, 1);
  if (v == 0) s.fail_key(key, "must be 1 or -1");
  return static_cast<int>(v);
}

DevicesConfig read_devices(Section s) {
  DevicesConfig d;
  d.can_interface = s.text("can_interface");
  d.can_bitrate_bps = s.positive("can_bitrate_bps");
  Section m = s.section("motors");
  if (m.text("protocol") != "vesc") m.fail_key("protocol", "only 'vesc' is implemented");
  d.left_controller_id = static_cast<std::uint8_t>(m.integer("left_controller_id", 0, 254));
  d.right_controller_id = static_cast<std::uint8_t>(m.integer("right_controller_id", 0, 254));
  if (d.left_controller_id == d.right_controller_id)
    m.fail_key("right_controller_id", "must differ from left_controller_id");
  d.left_sign = sign(m, "left_sign");
  d.right_sign = sign(m, "right_sign");
  d.motor_status_timeout_s = m.positive("status_timeout_s");
  d.vesc_status1_hz = m.positive("status1_rate_hz");
  d.vesc_status5_hz = m.positive("status5_rate_hz");
  d.vesc_timeout_s = m.positive("firmware_timeout_s");
  m.finish();
  Section i = s.section("imu");
  d.imu_source_address = static_cast<std::uint8_t>(i.integer("source_address", 0, 253));
  d.imu_rate_priority = static_cast<std::uint8_t>(i.integer("rate_priority", 0, 7));
  d.imu_accel_priority = static_cast<std::uint8_t>(i.integer("accel_priority", 0, 7));
  d.imu_rate_hz = i.positive("rate_hz");
  d.imu_timeout_s = i.positive("timeout_s");
  d.imu_forward_sign = sign(i, "forward_sign");
  d.imu_up_sign = sign(i, "up_sign");
  d.imu_pitch_rate_sign = sign(i, "pitch_rate_sign");
  i.finish();
  Section e = s.section("encoder");
  d.encoder_spi = e.text("spi");
  if (d.encoder_spi != "spidev" && d.encoder_spi != "socket")
    e.fail_key("spi", "must be 'spidev' or 'socket'");
  d.spidev_device = e.text("spidev_device");
  d.spi_speed_hz = static_cast<std::uint32_t>(e.integer("spi_speed_hz", 1000, 10000000));
  d.spi_bits_per_word = static_cast<std::uint8_t>(e.integer("spi_bits_per_word", 8, 16));
  if (d.spi_bits_per_word != 8 && d.spi_bits_per_word != 16)
    e.fail_key("spi_bits_per_word", "must be 8 or 16");
  d.spi_socket_path = e.text("socket_path");
  d.encoder_sign = sign(e, "sign");
  d.encoder_max_failures = static_cast<int>(e.integer("max_consecutive_failures", 1, 1000));
  e.finish();
  s.finish();
  return d;
}

RtConfig read_rt(Section s) {
  RtConfig r;
  r.scheduling = s.text("scheduling");
  if (r.scheduling != "fifo" && r.scheduling != "other")
    s.fail_key("scheduling", "must be 'fifo' or 'other'");
  r.priority = static_cast<int>(s.integer("priority", 1, 99));
  r.cpu = static_cast<int>(s.integer("cpu", -1, 1023));
  r.lock_memory = s.boolean("lock_memory");
  r.stack_prefault_bytes =
      static_cast<std::size_t>(s.integer("stack_prefault_bytes", 0, 64L << 20));
  r.controller = s.text("controller");
  if (r.controller != "lqr" && r.controller != "pid" && r.controller != "switching" &&
      r.controller != "weighted") {
    s.fail_key("controller", "must be lqr, pid, switching or weighted");
  }
  r.fall_tilt_rad = s.positive("fall_tilt_rad");
  r.estimator_warmup_s = s.non_negative("estimator_warmup_s");
  r.fault_resume_s = s.non_negative("fault_resume_s");
  r.clock = s.text("clock");
  if (r.clock != "wall" && r.clock != "simulation")
    s.fail_key("clock",
               "must be 'wall' (a robot) or 'simulation' (a lockstep run), got '" + r.clock + "'");
  s.finish();
  return r;
}

TelemetryConfig read_telemetry(Section s, double period_s, const RtConfig& rt) {
  TelemetryConfig t;
  t.enabled = s.boolean("enabled");
  t.domain_id = static_cast<int>(s.integer("domain_id", 0, 232));
  t.cyclone_config = s.text("cyclone_config");  // made relative to its file's folder on loading
  t.state_decimation = static_cast<int>(s.integer("state_decimation", 1, 1000));
  t.diagnostics_rate_hz = s.positive("diagnostics_rate_hz");
  if (t.diagnostics_rate_hz > 1.0 / period_s)
    s.fail_key("diagnostics_rate_hz", "must not exceed the control rate");
  t.publisher_priority = static_cast<int>(s.integer("publisher_priority", 0, 98));
  if (t.publisher_priority > 0 && rt.scheduling != "fifo")
    s.fail_key("publisher_priority", "must be 0 when rt.scheduling is not fifo");
  if (t.publisher_priority >= rt.priority)
    s.fail_key("publisher_priority", "must be below rt.priority (the loop preempts telemetry)");
  Section cmd = s.section("commands");
  t.commands_enabled = cmd.boolean("enabled");
  t.start_armed = cmd.boolean("start_armed");
  if (!t.start_armed && !(t.enabled && t.commands_enabled)) {
    cmd.fail_key("start_armed",
                 "false needs telemetry.enabled and commands.enabled true (else nothing can arm)");
  }
  cmd.finish();
  s.finish();
  return t;
}

YAML::Node load_yaml(const std::string& path, const std::string& what) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw std::runtime_error(path + ": cannot open the " + what + " file");
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ": not valid YAML: " + e.what());
  }
}

// A file path in a file is relative to that file's folder, so that a configuration and its
// Cyclone file travel together, also when a later file (an overlay) sets it.
void resolve_relative_paths(YAML::Node& root, const std::string& file) {
  if (!root.IsMap() || !root["telemetry"].IsMap()) return;
  YAML::Node t = root["telemetry"];
  if (!t["cyclone_config"].IsScalar()) return;
  const std::string p = t["cyclone_config"].as<std::string>();
  if (p.empty() || p.front() == '/') return;
  t["cyclone_config"] = (std::filesystem::path(file).parent_path() / p).string();
}

// A later file's keys replace an earlier one's; maps are merged key by key.
void merge_into(YAML::Node& base, const YAML::Node& over) {
  for (const auto& kv : over) {
    const auto key = kv.first.as<std::string>();
    YAML::Node into = base[key];
    if (into.IsMap() && kv.second.IsMap()) {
      merge_into(into, kv.second);
    } else {
      base[key] = kv.second;
    }
  }
}

Config read(const YAML::Node& root, const std::string& source) {
  Section top(root, "", source);
  Config c;
  c.source = source;
  c.robot = read_robot(top.section("robot"));
  c.power = read_power(top.section("power_stage"));
  c.sensors = read_sensors(top.section("sensors"));
  c.control = read_control(top.section("control"));
  c.estimation = read_estimation(top.section("estimation"), c.robot, c.control.period_s);
  c.estimation.imu_height_m = c.sensors.imu_height_m;
  c.simulation = read_simulation(top.section("simulation"), c.control.period_s);
  c.devices = read_devices(top.section("devices"));
  c.rt = read_rt(top.section("rt"));
  c.telemetry = read_telemetry(top.section("telemetry"), c.control.period_s, c.rt);
  c.robot.battery_V = c.power.battery_V;
  c.robot.pwm_bits = c.power.pwm_bits;
  top.finish();
  return c;
}

}  // namespace

BallScrewParams load_ball_screw(const std::string& path) {
  const YAML::Node root = load_yaml(path, "ball-screw");
  Section top(root, "", path);
  BallScrewParams p;
  Section m = top.section("motor");
  p.resistance_ohm = m.positive("resistance_ohm");
  p.inductance_H = m.positive("inductance_H");
  p.torque_constant_Nm_per_A = m.positive("torque_constant_Nm_per_A");
  p.back_emf_V_s_per_rad = m.positive("back_emf_V_s_per_rad");
  p.rotor_inertia_kgm2 = m.positive("rotor_inertia_kgm2");
  p.motor_viscous_Nm_s_per_rad = m.non_negative("viscous_Nm_s_per_rad");
  p.supply_V = m.positive("supply_V");
  m.finish();
  Section sc = top.section("screw");
  p.lead_m = sc.positive("lead_m");
  const double d = sc.positive("diameter_m");
  const double len = sc.positive("length_m");
  const double rho = sc.positive("density_kg_per_m3");
  const double e = sc.positive("youngs_modulus_Pa");
  const double zeta = sc.non_negative("contact_damping_ratio");
  p.backlash_m = sc.non_negative("backlash_m");
  sc.finish();
  const double area = std::numbers::pi * d * d / 4.0;
  const double screw_mass = rho * area * len;
  p.screw_inertia_kgm2 = 0.5 * screw_mass * (d / 2.0) * (d / 2.0);
  p.axial_stiffness_N_per_m = e * area / len;
  Section t = top.section("table");
  p.table_mass_kg = t.positive("mass_kg");
  p.table_viscous_N_s_per_m = t.non_negative("viscous_N_s_per_m");
  t.finish();
  // Contact damping from the ratio of the nut-table mode: motor side reflected to the table.
  const double to_rot = 2.0 * std::numbers::pi / p.lead_m;
  const double m_motor = (p.rotor_inertia_kgm2 + p.screw_inertia_kgm2) * to_rot * to_rot;
  const double m_reduced = m_motor * p.table_mass_kg / (m_motor + p.table_mass_kg);
  p.contact_damping_N_s_per_m = 2.0 * zeta * std::sqrt(p.axial_stiffness_N_per_m * m_reduced);
  Section me = top.section("measurement");
  p.period_s = me.positive("period_s");
  p.substeps = static_cast<int>(me.integer("substeps", 1, 10000));
  p.encoder_resolution_m = me.non_negative("scale_resolution_m");
  p.noise_std_m = me.non_negative("noise_std_m");
  me.finish();
  top.finish();
  return p;
}

Config parse_config(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(source + ": not valid YAML: " + e.what());
  }
  resolve_relative_paths(root, source);
  return read(root, source);
}

Config load_config(const std::string& path) {
  return load_config(std::vector<std::string>{path});
}

Config load_config(const std::vector<std::string>& paths) {
  if (paths.empty()) throw std::invalid_argument("load_config: no configuration file given");
  YAML::Node merged;
  std::string source;
  for (const std::string& path : paths) {
    YAML::Node root = load_yaml(path, "configuration");
    if (!root.IsMap()) throw std::runtime_error(path + ": the file must be a YAML map");
    resolve_relative_paths(root, path);
    if (source.empty()) {
      merged = root;
      source = path;
    } else {
      merge_into(merged, root);
      source += " + " + path;
    }
  }
  return read(merged, source);
}

BacklashModelKind parse_backlash_model(const std::string& name) {
  if (name == "none") return BacklashModelKind::kNone;
  if (name == "hysteresis") return BacklashModelKind::kHysteresis;
  if (name == "sandwich") return BacklashModelKind::kSandwich;
  throw std::invalid_argument("unknown backlash model '" + name + "' (none, hysteresis, sandwich)");
}

const char* to_string(BacklashModelKind kind) noexcept {
  switch (kind) {
    case BacklashModelKind::kNone:
      return "none";
    case BacklashModelKind::kHysteresis:
      return "hysteresis";
    case BacklashModelKind::kSandwich:
      return "sandwich";
  }
  return "?";
}

}  // namespace balancer
