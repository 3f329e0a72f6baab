#include "balancer/rt/loop/device_health.hpp"

#include <algorithm>
#include <cmath>

#include "balancer/drivers/nanoseconds.hpp"
#include "balancer/rt/loop/heartbeat.hpp"

namespace balancer {
namespace {

// Nothing received yet (stamp 0), too old, or from the future (a clock that went back: never a
// fresh device).
bool stale(std::int64_t stamp_ns, std::int64_t now_ns, std::int64_t timeout_ns) noexcept {
  const std::int64_t age = now_ns - stamp_ns;
  return stamp_ns == 0 || age < 0 || age > timeout_ns;
}

}  // namespace

DeviceHealth::DeviceHealth(const DevicesConfig& dc, double period_s)
    : dc_(dc),
      imu_timeout_ns_(seconds_to_ns(dc.imu_timeout_s)),
      status_timeout_ns_(seconds_to_ns(dc.motor_status_timeout_s)),
      battery_timeout_ns_(seconds_to_ns(3.0 / dc.vesc_status5_hz)),
      temp_timeout_ns_(seconds_to_ns(3.0 / dc.vesc_status4_hz)),
      poll_period_cycles_(static_cast<std::uint64_t>(
          std::max(2.0, std::round(1.0 / (dc.fault_poll_hz * period_s))))) {
  // 3 of the polls as they go out (whole cycles), not of the configured rate.
  fault_answer_timeout_ns_ =
      3 * static_cast<std::int64_t>(poll_period_cycles_) * seconds_to_ns(period_s);
}

void DeviceHealth::read_encoder(As5047pEncoder& encoder) noexcept {
  const As5047pEncoder::Reading enc = encoder.read();
  if (!enc.valid) {
    ++encoder_failures_;
    return;
  }
  encoder_failures_ = 0;
  motor_angle_rad_ = dc_.encoder_sign * enc.angle_rad;
  have_angle_ = true;
}

std::uint32_t DeviceHealth::driver_faults(HealthDevices d, std::int64_t loop_ns,
                                          EventLog& log) noexcept {
  const MotorDriver* motors[2] = {&d.left, &d.right};
  const std::uint32_t fault_bits[2] = {kFaultLeftDriver, kFaultRightDriver};
  const std::uint32_t heat_bits[2] = {kFaultLeftOverTemp, kFaultRightOverTemp};
  const std::uint32_t cold_bits[2] = {kFaultLeftTempSensor, kFaultRightTempSensor};
  std::uint32_t faults = 0;
  for (int i = 0; i < 2; ++i) {
    const MotorStatus& m = motors[i]->status();
    if (m.fault_code != fault_logged_[i]) {  // each new code once, its clearing too
      fault_logged_[i] = m.fault_code;
      if (m.fault_code != 0) log(loop_ns, LoopEvent::kDriverFault, i, m.fault_code);
    }
    if (m.fault_code != 0) faults |= fault_bits[i];
    // A reading that is not a number is not a temperature below the limit.
    if (m.last_temp_ns != 0 && !(m.fet_temp_C <= dc_.fet_temp_max_C)) faults |= heat_bits[i];
    if (m.last_temp_ns != 0 && m.fet_temp_C < dc_.fet_temp_min_C) faults |= cold_bits[i];
  }
  return faults;
}

std::uint32_t DeviceHealth::stale_devices(HealthDevices d, const CanBus& bus, LoopState state,
                                          CycleTime t, EventLog& log) noexcept {
  const bool log_stale = !stale_logged_ && state != LoopState::kWaiting;
  const std::int64_t imu_stamp = std::min(d.imu.rate_time_ns(), d.imu.accel_time_ns());
  std::uint32_t causes = 0;
  if (stale(imu_stamp, t.bus_ns, imu_timeout_ns_)) {  // both PGNs: the older one counts
    if (log_stale) log(t.loop_ns, LoopEvent::kImuStale, (t.bus_ns - imu_stamp) / 1000);
    causes |= kFaultImuStale;
  }
  if (!have_angle_ || encoder_failures_ >= dc_.encoder_max_failures) {
    if (log_stale) log(t.loop_ns, LoopEvent::kEncoderStale, encoder_failures_);
    causes |= kFaultEncoderStale;
  }
  // Bus-off: the controller sends nothing, stops included, until it restarts.
  if (bus.errors().level == CanErrorState::Level::kBusOff) causes |= kFaultCanBusOff;
  causes |= stale_motor(d.left.status(), 0, t, log_stale, log);
  causes |= stale_motor(d.right.status(), 1, t, log_stale, log);
  return causes;
}

std::uint32_t DeviceHealth::stale_motor(const MotorStatus& m, int i, CycleTime t, bool log_stale,
                                        EventLog& log) const noexcept {
  const std::uint32_t motor_bits[2] = {kFaultLeftMotorStale, kFaultRightMotorStale};
  const std::uint32_t battery_bits[2] = {kFaultLeftBattery, kFaultRightBattery};
  const std::uint32_t health_bits[2] = {kFaultLeftHealthStale, kFaultRightHealthStale};
  std::uint32_t causes = 0;
  if (stale(m.last_status_ns, t.bus_ns, status_timeout_ns_)) {
    if (log_stale) log(t.loop_ns, LoopEvent::kMotorStale, i, (t.bus_ns - m.last_status_ns) * 1e-9);
    causes |= motor_bits[i];
  }
  // Each driver's own battery reading: present, recent and plausible, or no duty from it.
  if (stale(m.last_input_V_ns, t.bus_ns, battery_timeout_ns_) ||
      !(m.input_V >= dc_.battery_min_V && m.input_V <= dc_.battery_max_V)) {
    causes |= battery_bits[i];
  }
  // Its health: a recent answer with its fault code, and recent temperatures.
  if (stale(m.last_fault_ns, t.bus_ns, fault_answer_timeout_ns_) ||
      stale(m.last_temp_ns, t.bus_ns, temp_timeout_ns_)) {
    causes |= health_bits[i];
  }
  return causes;
}

std::uint32_t DeviceHealth::unheard_devices(HealthDevices d) const noexcept {
  const auto driver = [](const MotorStatus& m, std::uint32_t status, std::uint32_t temp,
                         std::uint32_t input, std::uint32_t fault) {
    return (m.last_status_ns == 0 ? status : 0u) | (m.last_temp_ns == 0 ? temp : 0u) |
           (m.last_input_V_ns == 0 ? input : 0u) | (m.last_fault_ns == 0 ? fault : 0u);
  };
  using namespace unheard;
  return (d.imu.rate_time_ns() == 0 ? kImuRate : 0u) |
         (d.imu.accel_time_ns() == 0 ? kImuAccel : 0u) | (have_angle_ ? 0u : kEncoder) |
         driver(d.left.status(), kLeftStatus, kLeftTemp, kLeftInput, kLeftFault) |
         driver(d.right.status(), kRightStatus, kRightTemp, kRightInput, kRightFault);
}

}  // namespace balancer
