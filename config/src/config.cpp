#include "balancer/config/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <sstream>

#include "yaml_section.hpp"

namespace balancer {
namespace {

using yaml_section::Problems;
using yaml_section::Section;

constexpr double kPi = std::numbers::pi;

RobotParams read_robot(Section s) {
  RobotParams r;
  r.body_mass_kg = s.number("body_mass_kg", 0.05, 500.0);
  r.com_height_m = s.number("com_height_m", 0.005, 5.0);
  r.body_inertia_kgm2 = s.number("body_inertia_kgm2", 0.0, 500.0);
  r.wheel_mass_kg = s.number("wheel_mass_kg", 0.0, 50.0);
  r.wheel_radius_m = s.number("wheel_radius_m", 0.005, 1.0);
  r.wheel_inertia_kgm2 = s.number("wheel_inertia_kgm2", 0.0, 10.0);
  r.motor_count = static_cast<int>(s.integer("motor_count", 1, 8));
  r.armature_resistance_ohm = s.number("armature_resistance_ohm", 1e-3, 1e3);
  r.armature_inductance_H = s.number("armature_inductance_H", 0.0, 1.0);
  r.back_emf_V_s_per_rad = s.number("back_emf_V_s_per_rad", 1e-4, 10.0);
  r.torque_constant_Nm_per_A = s.number("torque_constant_Nm_per_A", 1e-4, 10.0);
  r.viscous_friction_Nm_s_per_rad = s.number("viscous_friction_Nm_s_per_rad", 0.0, 1.0);
  r.rotor_inertia_at_wheel_kgm2 = s.number("rotor_inertia_at_wheel_kgm2", 1e-7, 10.0);
  r.gear_ratio = s.number("gear_ratio", 1.0, 1000.0);
  r.backlash_gap_motor_rad = s.number("backlash_gap_motor_rad", 1e-4, 2.0 * kPi);
  r.shaft_stiffness_Nm_per_rad = s.number("shaft_stiffness_Nm_per_rad", 0.01, 1e6);
  r.shaft_damping_Nm_s_per_rad = s.number("shaft_damping_Nm_s_per_rad", 1e-6, 1e3);
  r.imu_height_m = s.number("imu_height_m", -1.0, 2.0);
  r.gravity_mps2 = s.number("gravity_mps2", 9.7, 9.9);  // anywhere on Earth's surface
  s.finish();
  return r;
}

StateEstimatorParams read_estimation(Section s, const RobotParams& robot, double period_s,
                                     const Problems& problems) {
  StateEstimatorParams p;
  p.period_s = period_s;
  p.gear_ratio = robot.gear_ratio;
  p.tilt_filter = s.choice("tilt_filter", {"kalman", "complementary"}) == "kalman"
                      ? TiltFilterKind::kKalman
                      : TiltFilterKind::kComplementary;
  Section k = s.section("kalman");
  p.kalman.period_s = period_s;
  p.kalman.gyro_noise_rad_s = k.number("gyro_noise_rad_s", 1e-6, 1.0);
  p.kalman.bias_random_walk_rad_s2 = k.number("bias_random_walk_rad_s2", 1e-9, 1.0);
  p.kalman.accel_tilt_noise_rad = k.number("accel_tilt_noise_rad", 1e-5, 1.0);
  p.kalman.initial_bias_std_rad_s = k.number("initial_bias_std_rad_s", 1e-6, 1.0);
  p.kalman.accel_gate_mps2 = k.number("accel_gate_mps2", 0.0, 20.0);
  p.kalman.gravity_mps2 = robot.gravity_mps2;
  k.finish();
  p.complementary_time_constant_s = s.number("complementary_time_constant_s", 1e-3, 100.0);
  p.encoder_bandwidth_rad_s = s.number("encoder_bandwidth_rad_s", 1.0, 1e4);
  if (problems.none() && p.encoder_bandwidth_rad_s * period_s > 0.5) {
    s.fail_key("encoder_bandwidth_rad_s", "must be <= 0.5 / control.period_s");
  }
  p.backlash.gap_rad = robot.backlash_gap_motor_rad;
  p.motion_compensation_filter_s = s.number("motion_compensation_filter_s", 0.0, 1.0);
  p.wheel_radius_m = robot.wheel_radius_m;
  p.imu_height_m = robot.imu_height_m;
  p.backlash.reversal_hysteresis_rad =
      s.number("backlash_reversal_hysteresis_rad", 1e-5, 2.0 * kPi);
  Section lo = s.section("load_observer");
  p.load.period_s = period_s;
  p.load.gear_ratio = robot.gear_ratio;
  p.load.model = axle_momentum_model(robot);
  p.load.kalman = p.kalman;
  p.load.wheel_radius_m = robot.wheel_radius_m;
  p.load.imu_height_m = robot.imu_height_m;
  p.load.motion_compensation_filter_s = p.motion_compensation_filter_s;
  p.load.momentum_bandwidth_rad_s = lo.number("momentum_bandwidth_rad_s", 0.01, 0.1 / period_s);
  p.load.wheel_bandwidth_rad_s = lo.number("wheel_bandwidth_rad_s", 0.01, 0.1 / period_s);
  lo.finish();
  if (problems.none() && !(p.backlash.reversal_hysteresis_rad < p.backlash.gap_rad)) {
    s.fail_key("backlash_reversal_hysteresis_rad",
               "must be smaller than the gap (robot.backlash_gap_motor_rad)");
  }
  s.finish();
  return p;
}

ControlConfig read_control(Section s, const Problems& problems) {
  ControlConfig c;
  c.period_s = s.number("period_s", 1e-4, 0.02);
  c.voltage_limit_V = s.number("voltage_limit_V", 0.1, 100.0);
  Section l = s.section("lqr");
  c.lqr.state_weights << l.number("tilt_weight", 0.0, 1e8), l.number("tilt_rate_weight", 0.0, 1e8),
      l.number("wheel_weight", 0.0, 1e8), l.number("wheel_rate_weight", 0.0, 1e8);
  c.lqr.input_weight = l.number("voltage_weight", 1e-8, 1e8);
  l.finish();
  Section p = s.section("pid");
  c.pid.kp = p.number("kp_V_per_rad", 0.0, 1e4);
  c.pid.ki = p.number("ki_V_per_rad_s", 0.0, 1e4);
  c.pid.kd = p.number("kd_V_s_per_rad", 0.0, 1e4);
  c.pid.derivative_filter_s = p.number("derivative_filter_s", 0.0, 1.0);
  c.pid_wheel_rate_gain_V_s_per_rad = p.number("wheel_rate_gain_V_s_per_rad", 0.0, 1e3);
  c.pid_wheel_gain_V_per_rad = p.number("wheel_gain_V_per_rad", 0.0, 1e3);
  c.pid.output_min = -c.voltage_limit_V;
  c.pid.output_max = c.voltage_limit_V;
  c.pid.period_s = c.period_s;
  p.finish();
  Section b = s.section("backlash");
  c.backlash_u_max_V = b.number("u_max_V", 0.1, 100.0);
  b.finish();
  Section w = s.section("weighting");
  c.hb_rad = w.number("hb_rad", 0.0, kPi / 2.0);
  c.mb_rad = w.number("mb_rad", 1e-3, kPi / 2.0);
  if (problems.none() && !(c.hb_rad < c.mb_rad)) w.fail_key("hb_rad", "must be < mb_rad");
  w.finish();
  s.finish();
  return c;
}

// A Linux interface name: 1..15 characters (IFNAMSIZ - 1), no '/' or white space.
std::string interface_name(Section& s, const std::string& key) {
  std::string name = s.text(key, 15);
  if (name.empty() || name.find_first_of("/ \t\n:") != std::string::npos) {
    s.fail_key(key, "must be a network interface name (1..15 characters, no '/', ':' or space)");
  }
  return name;
}

// An absolute path that fits where it goes (a socket's sun_path holds 107 characters).
std::string absolute_path(Section& s, const std::string& key, std::size_t max_length) {
  std::string path = s.text(key, max_length);
  if (path.empty() || path.front() != '/') s.fail_key(key, "must be an absolute path");
  return path;
}

DevicesConfig read_devices(Section s, const Problems& problems) {
  DevicesConfig d;
  d.can_interface = interface_name(s, "can_interface");
  d.can_bitrate_bps = s.number("can_bitrate_bps", 1e4, 1e6);  // classical CAN
  Section m = s.section("motors");
  (void)m.choice("protocol", {"vesc"});
  d.left_controller_id = static_cast<std::uint8_t>(m.integer("left_controller_id", 0, 254));
  d.right_controller_id = static_cast<std::uint8_t>(m.integer("right_controller_id", 0, 254));
  if (problems.none() && d.left_controller_id == d.right_controller_id)
    m.fail_key("right_controller_id", "must differ from left_controller_id");
  d.left_sign = m.sign("left_sign");
  d.right_sign = m.sign("right_sign");
  d.motor_status_timeout_s = m.number("status_timeout_s", 1e-3, 0.5);
  d.vesc_status1_hz = m.number("status1_rate_hz", 1.0, 1000.0);
  d.vesc_status4_hz = m.number("status4_rate_hz", 0.1, 1000.0);
  d.vesc_status5_hz = m.number("status5_rate_hz", 0.1, 1000.0);
  if (problems.none() && d.motor_status_timeout_s < 2.0 / d.vesc_status1_hz)
    m.fail_key("status_timeout_s", "must be at least two status periods (2 / status1_rate_hz)");
  d.battery_min_V = m.number("battery_min_V", 1.0, 100.0);
  d.battery_max_V = m.number("battery_max_V", 1.0, 100.0);
  if (problems.none() && !(d.battery_min_V < d.battery_max_V))
    m.fail_key("battery_min_V", "must be below battery_max_V");
  d.fet_temp_max_C = m.number("fet_temp_max_C", 20.0, 120.0);
  d.fet_temp_min_C = m.number("fet_temp_min_C", -60.0, 10.0);
  d.host_id = static_cast<std::uint8_t>(m.integer("host_id", 0, 254));
  if (problems.none() && (d.host_id == d.left_controller_id || d.host_id == d.right_controller_id))
    m.fail_key("host_id", "must differ from both controller ids");
  d.fault_poll_hz = m.number("fault_poll_hz", 0.5, 100.0);
  m.finish();
  Section i = s.section("imu");
  d.imu_source_address = static_cast<std::uint8_t>(i.integer("source_address", 0, 253));
  d.imu_rate_priority = static_cast<std::uint8_t>(i.integer("rate_priority", 0, 7));
  d.imu_accel_priority = static_cast<std::uint8_t>(i.integer("accel_priority", 0, 7));
  d.imu_rate_hz = i.number("rate_hz", 1.0, 2000.0);
  d.imu_timeout_s = i.number("timeout_s", 1e-3, 0.1);
  if (problems.none() && d.imu_timeout_s < 1.0 / d.imu_rate_hz)
    i.fail_key("timeout_s", "must be at least one IMU period (1 / rate_hz)");
  d.imu_forward_sign = i.sign("forward_sign");
  d.imu_up_sign = i.sign("up_sign");
  d.imu_pitch_rate_sign = i.sign("pitch_rate_sign");
  i.finish();
  Section e = s.section("encoder");
  d.encoder_spi = e.choice("spi", {"spidev", "socket"});
  d.spidev_device = absolute_path(e, "spidev_device", 255);
  d.spi_speed_hz = static_cast<std::uint32_t>(e.integer("spi_speed_hz", 1000, 10000000));
  d.spi_bits_per_word = static_cast<std::uint8_t>(e.integer("spi_bits_per_word", 8, 16));
  if (d.spi_bits_per_word != 8 && d.spi_bits_per_word != 16)
    e.fail_key("spi_bits_per_word", "must be 8 or 16");
  d.spi_socket_path = absolute_path(e, "socket_path", 107);
  d.encoder_sign = e.sign("sign");
  d.encoder_max_failures = static_cast<int>(e.integer("max_consecutive_failures", 1, 100));
  e.finish();
  s.finish();
  return d;
}

RtConfig read_rt(Section s, const Problems& problems) {
  RtConfig r;
  r.scheduling = s.choice("scheduling", {"fifo", "other"});
  r.priority = static_cast<int>(s.integer("priority", 1, 99));
  r.cpu = static_cast<int>(s.integer("cpu", -1, 1023));
  r.lock_memory = s.boolean("lock_memory");
  r.stack_prefault_bytes =
      static_cast<std::size_t>(s.integer("stack_prefault_bytes", 0, 64L << 20));
  r.cpu_dma_latency_us = static_cast<int>(s.integer("cpu_dma_latency_us", -1, 2000000000));
  r.controller = s.choice("controller", {"lqr", "pid", "switching", "weighted", "load-lqr"});
  r.fall_tilt_rad = s.number("fall_tilt_rad", 0.05, 1.5);
  r.estimator_warmup_s = s.number("estimator_warmup_s", 0.0, 60.0);
  r.fault_resume_s = s.number("fault_resume_s", 0.0, 0.5);
  r.start_tilt_rad = s.number("start_tilt_rad", 0.01, 0.35);  // 20 deg
  r.resume_tilt_rad = s.number("resume_tilt_rad", 0.01, 0.35);
  r.resume_settle_s = s.number("resume_settle_s", 0.0, 0.1);
  r.resume_min_balancing_s = s.number("resume_min_balancing_s", 0.0, 60.0);
  r.arm_timeout_s = s.number("arm_timeout_s", 0.0, 3600.0);
  if (problems.none() && r.arm_timeout_s > 0.0 && r.arm_timeout_s <= r.estimator_warmup_s)
    s.fail_key("arm_timeout_s", "must be 0 (never) or longer than estimator_warmup_s");
  if (problems.none() && r.start_tilt_rad >= r.fall_tilt_rad)
    s.fail_key("start_tilt_rad", "must be below fall_tilt_rad");
  if (problems.none() && r.resume_tilt_rad >= r.fall_tilt_rad)
    s.fail_key("resume_tilt_rad", "must be below fall_tilt_rad");
  r.latch_file = absolute_path(s, "latch_file", 4096);
  r.record = s.text("record", 4096);
  if (!r.record.empty() && r.record.front() != '/')
    s.fail_key("record", "must be \"\" (no recording) or an absolute path");
  r.watchdog_progress = s.number("watchdog_progress", 0.001, 1.0);
  r.clock = s.choice("clock", {"wall", "simulation"});
  s.finish();
  return r;
}

// Whether Cyclone XML configures DDS Security itself, outside its comments: an element Security
// (or its old name DDSSecurity), which Cyclone matches whatever its case, and in XML given
// inline by any unique beginning of its name ("<Se").
bool xml_names_dds_security(std::string text) {
  for (auto at = text.find("<!--"); at != std::string::npos; at = text.find("<!--", at)) {
    const auto end = text.find("-->", at);
    text.erase(at, end == std::string::npos ? std::string::npos : end + 3 - at);
  }
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (auto at = text.find('<'); at != std::string::npos; at = text.find('<', at + 1)) {
    std::size_t end = at + 1;
    while (end < text.size() && std::isalnum(static_cast<unsigned char>(text[end]))) ++end;
    const std::string name = text.substr(at + 1, end - at - 1);
    if (name == "ddssecurity" || (name.size() >= 2 && std::string("security").rfind(name, 0) == 0))
      return true;
  }
  return false;
}

// A file's text; "" for a path that is no regular file (a folder: libstdc++ throws
// std::ios_base::failure on reading one) or that cannot be read. The callers name those.
std::string file_text(const std::string& path) {
  std::error_code no_throw;
  if (!std::filesystem::is_regular_file(path, no_throw)) return {};
  std::ifstream in(path);
  try {
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  } catch (const std::ios_base::failure&) {
    return {};
  }
}

// The same of what CYCLONEDDS_URI gives Cyclone: a comma-separated list whose items are XML
// inline (from a '<' on) or files (file://PATH or a plain PATH), in any mix.
bool uri_names_dds_security(const std::string& uri) {
  std::stringstream items(uri);
  for (std::string item; std::getline(items, item, ',');) {
    item.erase(0, item.find_first_not_of(" \t\n"));
    item.erase(item.find_last_not_of(" \t\n") + 1);
    if (item.empty()) continue;
    if (item.front() == '<') {
      if (xml_names_dds_security(item)) return true;
      continue;
    }
    if (item.rfind("file://", 0) == 0) item.erase(0, 7);
    if (xml_names_dds_security(file_text(item))) return true;
  }
  return false;
}

TelemetryConfig read_telemetry(Section s, double period_s, const RtConfig& rt,
                               const Problems& problems) {
  TelemetryConfig t;
  t.enabled = s.boolean("enabled");
  t.domain_id = static_cast<int>(s.integer("domain_id", 0, 232));
  t.cyclone_config = s.text("cyclone_config", 4096);  // made relative to its file on loading
  std::error_code no_throw;
  if (!t.cyclone_config.empty() && !std::filesystem::is_regular_file(t.cyclone_config, no_throw))
    s.fail_key("cyclone_config", "no such file: " + t.cyclone_config);
  t.dds_security = s.choice("security", {"plain", "dds"}) == "dds";
  t.enclave = s.text("enclave", 4096);  // made relative to its file on loading
  if (t.dds_security && !std::filesystem::is_directory(t.enclave, no_throw)) {
    s.fail_key("enclave", t.enclave.empty()
                              ? "security: dds needs the folder of balancerd's identity"
                              : "no such folder: " + t.enclave);
  }
  if (t.dds_security && t.domain_id > 230)
    s.fail_key("domain_id", "must be at most 230 with security: dds (DDS Security's domain limit)");
  if (!t.dds_security && !t.enclave.empty())
    s.fail_key("enclave", "is used only with security: dds (set it to \"\" or security to dds)");
  if (!t.cyclone_config.empty() && xml_names_dds_security(file_text(t.cyclone_config))) {
    s.fail_key("cyclone_config",
               "has a <Security> section of its own: DDS Security is telemetry.security and "
               "telemetry.enclave, so leave it out of this file");
  }
  const char* uri = std::getenv("CYCLONEDDS_URI");
  if (t.enabled && t.cyclone_config.empty() && uri != nullptr && uri_names_dds_security(uri)) {
    s.fail_key("cyclone_config",
               "is \"\", so Cyclone reads CYCLONEDDS_URI, which has a <Security> section: DDS "
               "Security is telemetry.security and telemetry.enclave, so leave it out of there");
  }
  t.state_decimation = static_cast<int>(s.integer("state_decimation", 1, 1000));
  t.diagnostics_rate_hz = s.number("diagnostics_rate_hz", 0.1, 1000.0);
  if (problems.none() && t.diagnostics_rate_hz > 1.0 / period_s)
    s.fail_key("diagnostics_rate_hz", "must not exceed the control rate");
  t.publisher_priority = static_cast<int>(s.integer("publisher_priority", 0, 98));
  if (problems.none() && t.publisher_priority > 0 && rt.scheduling != "fifo")
    s.fail_key("publisher_priority", "must be 0 when rt.scheduling is not fifo");
  if (problems.none() && t.publisher_priority >= rt.priority)
    s.fail_key("publisher_priority", "must be below rt.priority (the loop preempts telemetry)");
  Section cmd = s.section("commands");
  t.commands_enabled = cmd.boolean("enabled");
  t.start_armed = cmd.boolean("start_armed");
  if (problems.none() && !t.start_armed && !(t.enabled && t.commands_enabled)) {
    cmd.fail_key("start_armed",
                 "false needs telemetry.enabled and commands.enabled true (else nothing can arm)");
  }
  cmd.finish();
  s.finish();
  return t;
}

// A file path in a file is relative to that file's folder, so that a configuration and its
// Cyclone file travel together, also when a later file (an overlay) sets it.
void resolve_relative_paths(YAML::Node& root, const std::string& file) {
  if (!root.IsMap() || !root["telemetry"].IsMap()) return;
  YAML::Node t = root["telemetry"];
  for (const char* key : {"cyclone_config", "enclave"}) {
    if (!t[key].IsScalar()) continue;
    const std::string p = t[key].Scalar();
    if (p.empty() || p.front() == '/') continue;
    t[key] = (std::filesystem::path(file).parent_path() / p).string();
  }
}

// A later file's keys replace an earlier one's; maps are merged key by key.
// An overlay's maps merge key by key. No file of ours nests more than a few levels; a map that
// contains itself (a YAML alias of its own anchor) would recurse without end.
void merge_into(YAML::Node& base, const YAML::Node& over, const std::string& path,
                const std::string& at = "", int depth = 0) {
  constexpr int kMaxDepth = 16;
  if (depth > kMaxDepth)
    throw ConfigError({path + ": " + at + ": maps nested deeper than " + std::to_string(kMaxDepth) +
                       " levels (a map that contains itself?)"});
  for (const auto& kv : over) {
    const std::string key = kv.first.Scalar();
    YAML::Node into = base[key];
    if (into.IsMap() && kv.second.IsMap()) {
      merge_into(into, kv.second, path, at.empty() ? key : at + "." + key, depth + 1);
    } else {
      base[key] = kv.second;
    }
  }
}

Config read(const YAML::Node& root, const std::string& source) {
  Problems problems(source);
  Section top(root, "", problems);
  Config c;
  c.source = source;
  c.robot = read_robot(top.section("robot"));
  c.control = read_control(top.section("control"), problems);
  c.estimation = read_estimation(top.section("estimation"), c.robot, c.control.period_s, problems);
  c.devices = read_devices(top.section("devices"), problems);
  c.rt = read_rt(top.section("rt"), problems);
  c.telemetry = read_telemetry(top.section("telemetry"), c.control.period_s, c.rt, problems);
  top.finish();
  problems.throw_if_any();
  return c;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const std::string& l : lines) s += (s.empty() ? "" : "\n") + l;
  return s;
}

}  // namespace

ConfigError::ConfigError(std::vector<std::string> problems)
    : std::runtime_error(joined(problems)), problems_(std::move(problems)) {}

Config parse_config(const std::string& yaml_text, const std::string& source) {
  YAML::Node root = yaml_section::parse_yaml(yaml_text, source);
  resolve_relative_paths(root, source);
  return read(root, source);
}

Config load_config(const std::string& path) {
  return load_config(std::vector<std::string>{path});
}

namespace {

YAML::Node merged_files(const std::vector<std::string>& paths, std::string& source) {
  if (paths.empty()) throw std::invalid_argument("load_config: no configuration file given");
  YAML::Node merged;
  for (const std::string& path : paths) {
    YAML::Node root = yaml_section::load_yaml(path, "configuration");
    if (!root.IsMap()) throw ConfigError({path + ": the file must be a YAML map"});
    resolve_relative_paths(root, path);
    if (source.empty()) {
      merged = root;
      source = path;
    } else {
      try {
        merge_into(merged, root, path);
      } catch (const YAML::Exception& e) {
        // An alias whose map an overlay replaces by a scalar (a map that contains itself): the
        // merge meets a node that is no longer a map.
        throw ConfigError({path + ": cannot be merged over the files before it (" + e.msg +
                           "): a map that contains itself through an alias?"});
      }
      source += " + " + path;
    }
  }
  return merged;
}

}  // namespace

Config load_config(const std::vector<std::string>& paths) {
  std::string source;
  const YAML::Node merged = merged_files(paths, source);
  return read(merged, source);
}

Config load_config(const std::vector<std::string>& paths, std::string& merged_yaml) {
  std::string source;
  const YAML::Node merged = merged_files(paths, source);
  Config c = read(merged, source);
  YAML::Emitter out;
  out << merged;
  merged_yaml = out.c_str();
  return c;
}

Config parse_recorded_config(const std::string& yaml_text, const std::string& source) {
  YAML::Node root = yaml_section::parse_yaml(yaml_text, source);
  if (root.IsMap() && root["telemetry"].IsMap()) {
    YAML::Node t = root["telemetry"];
    t["cyclone_config"] = "";
    t["security"] = "plain";
    t["enclave"] = "";
  }
  return read(root, source);
}

}  // namespace balancer
