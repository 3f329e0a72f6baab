// The robot's file loader on arbitrary text: parse_config, or, when the input holds the overlay
// marker line, load_config on two files (a robot's file, then an overlay merged over it).
// ConfigError is the loader's refusal and an expected outcome; any other exception escapes, and
// libFuzzer reports it as a crash. A file it accepts must hold what balancerd relies on.

#include <stdlib.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "fuzz_check.hpp"

namespace {

using namespace balancer;

constexpr std::string_view kOverlayMarker = "\n#--- overlay ---\n";
// Beside the shipped files, so that their relative cyclone_config resolves as it does for them.
const std::string kTextSource = BALANCER_SOURCE_DIR "/config/fuzz-input.yaml";

std::string scratch_dir;  // this process's own folder for the two files, under TMPDIR

void write_file(const std::string& path, std::string_view text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  FUZZ_CHECK(out.good());
}

bool starts_with_any(const std::string& s, const std::vector<std::string>& prefixes) {
  for (const std::string& p : prefixes) {
    if (s.starts_with(p + ":") || s.starts_with(p + " + ")) return true;
  }
  return false;
}

bool interface_name_ok(const std::string& n) {
  return !n.empty() && n.size() <= 15 && n.find_first_of("/ \t\n:") == std::string::npos;
}

// What config.cpp promises of a loaded file, beyond each number's own range.
void check_accepted(const Config& c) {
  FUZZ_CHECK(!c.source.empty());
  FUZZ_CHECK(std::isfinite(c.robot.body_mass_kg) && c.robot.motor_count >= 1 &&
             c.robot.motor_count <= 8);
  FUZZ_CHECK(c.control.period_s >= 1e-4 && c.control.period_s <= 0.02);
  FUZZ_CHECK(c.control.hb_rad < c.control.mb_rad);
  FUZZ_CHECK(c.control.pid.output_max == c.control.voltage_limit_V);
  FUZZ_CHECK(c.estimation.period_s == c.control.period_s);
  FUZZ_CHECK(c.estimation.encoder_bandwidth_rad_s * c.control.period_s <= 0.5);
  FUZZ_CHECK(c.estimation.backlash.reversal_hysteresis_rad < c.estimation.backlash.gap_rad);
  const DevicesConfig& d = c.devices;
  FUZZ_CHECK(interface_name_ok(d.can_interface));
  FUZZ_CHECK(d.left_controller_id != d.right_controller_id);
  FUZZ_CHECK(d.left_controller_id != 255 && d.right_controller_id != 255);  // 255: broadcast
  FUZZ_CHECK(d.motor_status_timeout_s >= 2.0 / d.vesc_status1_hz);
  FUZZ_CHECK(d.battery_min_V < d.battery_max_V);
  FUZZ_CHECK(d.imu_timeout_s >= 1.0 / d.imu_rate_hz);
  FUZZ_CHECK(d.spi_bits_per_word == 8 || d.spi_bits_per_word == 16);
  FUZZ_CHECK(d.encoder_spi == "spidev" || d.encoder_spi == "socket");
  FUZZ_CHECK(d.spidev_device.starts_with('/'));
  FUZZ_CHECK(d.spi_socket_path.starts_with('/') && d.spi_socket_path.size() <= 107);
  for (const int sign : {d.left_sign, d.right_sign, d.imu_forward_sign, d.imu_up_sign,
                         d.imu_pitch_rate_sign, d.encoder_sign}) {
    FUZZ_CHECK(sign == 1 || sign == -1);
  }
  const RtConfig& rt = c.rt;
  FUZZ_CHECK(rt.scheduling == "fifo" || rt.scheduling == "other");
  FUZZ_CHECK(rt.clock == "wall" || rt.clock == "simulation");
  FUZZ_CHECK(rt.priority >= 1 && rt.priority <= 99);
  FUZZ_CHECK(rt.start_tilt_rad < rt.fall_tilt_rad && rt.resume_tilt_rad < rt.fall_tilt_rad);
  FUZZ_CHECK(rt.latch_file.starts_with('/'));
  FUZZ_CHECK(rt.arm_timeout_s == 0.0 || rt.arm_timeout_s > rt.estimator_warmup_s);
  (void)parse_controller(rt.controller);  // balancerd's next step; throws if the name is not one
  const TelemetryConfig& t = c.telemetry;
  FUZZ_CHECK(t.publisher_priority < rt.priority);
  FUZZ_CHECK(t.publisher_priority == 0 || rt.scheduling == "fifo");
  FUZZ_CHECK(t.diagnostics_rate_hz <= 1.0 / c.control.period_s);
  FUZZ_CHECK(t.start_armed || (t.enabled && t.commands_enabled));
  std::error_code no_throw;
  FUZZ_CHECK(t.cyclone_config.empty() ||
             std::filesystem::is_regular_file(t.cyclone_config, no_throw));
  FUZZ_CHECK(t.dds_security
                 ? std::filesystem::is_directory(t.enclave, no_throw) && t.domain_id <= 230
                 : t.enclave.empty());
}

void check_refused(const ConfigError& e, const std::vector<std::string>& sources) {
  FUZZ_CHECK(!e.problems().empty() && *e.what() != '\0');
  for (const std::string& p : e.problems()) FUZZ_CHECK(starts_with_any(p, sources));
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* tmp = getenv("TMPDIR");
  std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/balancer-fuzz-config-XXXXXX";
  FUZZ_CHECK(mkdtemp(pattern.data()) != nullptr);
  scratch_dir = pattern;
  std::atexit([] {
    std::error_code no_throw;
    std::filesystem::remove_all(scratch_dir, no_throw);
  });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::size_t marker = input.find(kOverlayMarker);
  if (marker == std::string_view::npos) {
    try {
      check_accepted(parse_config(std::string(input), kTextSource));
    } catch (const ConfigError& e) {
      check_refused(e, {kTextSource});
    }
    return 0;
  }
  const std::string robot = scratch_dir + "/robot.yaml";
  const std::string overlay = scratch_dir + "/overlay.yaml";
  write_file(robot, input.substr(0, marker + 1));
  write_file(overlay, input.substr(marker + kOverlayMarker.size()));
  try {
    check_accepted(load_config(std::vector<std::string>{robot, overlay}));
  } catch (const ConfigError& e) {
    check_refused(e, {robot, overlay});
  }
  return 0;
}
