#include "balancer/sim/simulated_robot.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/nanoseconds.hpp"
#include "balancer/drivers/vesc_protocol.hpp"

namespace balancer {
namespace {

constexpr double kFetTempC = 35.0;  ///< a VESC's FETs at work, well below any limit
constexpr double kMotorTempC = 30.0;

}  // namespace

SimulatedRobot::SimulatedRobot(const SimulatedRobotParams& c, double initial_tilt_rad,
                               std::vector<Push> pushes, std::uint64_t seed, FaultPlan faults,
                               Held held)
    : c_(c),
      faults_(std::move(faults)),
      held_(held),
      model_(c.robot, c.simulation.backlash_model),
      sensors_(c.sensors, seed),
      vescs_{VescModel{c.devices.left_controller_id, c.simulation.vesc_firmware_timeout_s,
                       c.devices.vesc_status1_hz, c.devices.vesc_status4_hz,
                       c.devices.vesc_status5_hz},
             VescModel{c.devices.right_controller_id, c.simulation.vesc_firmware_timeout_s,
                       c.devices.vesc_status1_hz, c.devices.vesc_status4_hz,
                       c.devices.vesc_status5_hz}},
      pushes_(std::move(pushes)),
      period_ns_(seconds_to_ns(c.period_s)),
      substeps_(static_cast<int>(std::lround(c.simulation.physics_rate_hz * c.period_s))),
      imu_period_ns_(seconds_to_ns(1.0 / c.devices.imu_rate_hz)),
      s_(model_.rest_state(initial_tilt_rad)) {}

std::int64_t SimulatedRobot::time_ns() const noexcept {
  return static_cast<std::int64_t>(period_) * period_ns_;
}

unsigned SimulatedRobot::on_frame(const can_frame& f) noexcept {
  const std::int64_t t = time_ns();
  return (vescs_[0].on_frame(f, t) ? 1u : 0u) | (vescs_[1].on_frame(f, t) ? 2u : 0u);
}

unsigned SimulatedRobot::addressed(const can_frame& f) const noexcept {
  const auto a = vesc::address_of(f);
  if (!a || !vesc::decode_duty(f)) return 0;
  if (a->controller_id == vesc::kBroadcastId) return 3;
  return (a->controller_id == vescs_[0].id() ? 1u : 0u) |
         (a->controller_id == vescs_[1].id() ? 2u : 0u);
}

double SimulatedRobot::battery_V(std::int64_t t_ns) const noexcept {
  const Fault* sag = faults_.active(FaultKind::kUnderVoltage, t_ns);
  return sag != nullptr ? sag->value : c_.power.battery_V;
}

void SimulatedRobot::step() noexcept {
  const std::int64_t t = time_ns();
  const double t_s = t * 1e-9;
  // The bridges: duty * battery, or released (coasting; also while the firmware is in a fault).
  const int signs[2] = {c_.devices.left_sign, c_.devices.right_sign};
  double volts = 0.0;
  int driven = 0;
  for (int i = 0; i < 2; ++i) {
    const Fault* f = faults_.active(FaultKind::kVescFault, t, i);
    vescs_[i].set_fault(f != nullptr ? static_cast<std::uint8_t>(f->value) : 0);
    if (const auto d = vescs_[i].duty(t)) {
      volts += signs[i] * *d * battery_V(t);
      ++driven;
    }
  }
  volts = driven ? volts / 2.0 : 0.0;  // the planar model: both drives alike, their mean
  if (released_at_s_ < 0.0 && driven > 0 && held_ == Held::kUntilDriven) released_at_s_ = t_s;
  u_ = RobotInput{volts, 0.0, driven == 0};
  if (released_at_s_ >= 0.0 && !fell_) {
    const double since = t_s - released_at_s_;
    for (const Push& p : pushes_) {
      if (since >= p.at_s && since < p.at_s + 0.05) u_.disturbance_Nm += p.torque_Nm;
    }
    const double h = c_.period_s / substeps_;
    for (int j = 0; j < substeps_; ++j) model_.step(s_, u_, h);
    if (std::abs(s_.tilt_rad) > c_.simulation.fall_tilt_rad) fell_ = true;
    if (since >= 2.0) {
      if (!tilt_seen_) tilt_min_ = tilt_max_ = s_.tilt_rad;
      tilt_seen_ = true;
      tilt_min_ = std::min(tilt_min_, s_.tilt_rad);
      tilt_max_ = std::max(tilt_max_, s_.tilt_rad);
    }
  }
  applied_V_ = volts;
  ++period_;
}

std::size_t SimulatedRobot::device_frames(std::span<can_frame, kMaxFrames> out) noexcept {
  const DevicesConfig& dc = c_.devices;
  const std::int64_t t = time_ns();
  std::size_t n = 0;
  if (t >= next_imu_ns_) {
    next_imu_ns_ += imu_period_ns_;
    const bool free = released_at_s_ >= 0.0 && !fell_;
    const RobotAccelerations a = free ? model_.accelerations(s_, u_) : RobotAccelerations{};
    // Drawn even while the IMU is silent: the noise after a fault is the same as without it.
    const Measurements m = sensors_.sample(s_, a, c_.robot);
    j1939::AngularRate r;
    r.pitch_rad_s = dc.imu_pitch_rate_sign * m.gyro_rad_s;
    const j1939::Acceleration acc{0.0, dc.imu_forward_sign * m.accel_x_mps2,
                                  dc.imu_up_sign * m.accel_z_mps2};
    if (faults_.active(FaultKind::kImuSilent, t) == nullptr) {
      out[n++] = j1939::encode_angular_rate(dc.imu_rate_priority, dc.imu_source_address, r);
      out[n++] = j1939::encode_acceleration(dc.imu_accel_priority, dc.imu_source_address, acc);
    }
  }
  const int signs[2] = {dc.left_sign, dc.right_sign};
  for (int i = 0; i < 2; ++i) {
    VescModel& v = vescs_[i];
    const VescModel::Due due = v.due(t);
    const std::optional<std::uint8_t> asked_by = v.take_request();
    if (faults_.active(FaultKind::kMotorSilent, t, i) != nullptr) continue;
    if (due.status1) {
      const double motor_rpm = signs[i] * s_.motor_rate_rad_s * 60.0 / (2.0 * std::numbers::pi);
      out[n++] = vesc::encode_status1(v.id(), {static_cast<std::int32_t>(motor_rpm),
                                               signs[i] * s_.current_A, v.duty(t).value_or(0.0)});
    }
    if (due.status4) {
      const Fault* hot = faults_.active(FaultKind::kOverTemperature, t, i);
      out[n++] = vesc::encode_status4(
          v.id(), {hot != nullptr ? hot->value : kFetTempC, kMotorTempC, 0.0, 0.0});
    }
    if (due.status5 && faults_.active(FaultKind::kBatteryMissing, t, i) == nullptr) {
      const auto tacho =
          static_cast<std::int32_t>(signs[i] * s_.motor_rad / (2.0 * std::numbers::pi) * 6.0);
      const Fault* wrong = faults_.active(FaultKind::kBatteryReading, t, i);
      out[n++] =
          vesc::encode_status5(v.id(), {tacho, wrong != nullptr ? wrong->value : battery_V(t)});
    }
    if (asked_by) out[n++] = vesc::encode_fault_reply(v.id(), *asked_by, v.fault());
  }
  if (faults_.active(FaultKind::kCorruptFrames, t) != nullptr) out[n++] = corrupt_frame();
  return n;
}

can_frame SimulatedRobot::corrupt_frame() noexcept {
  const DevicesConfig& dc = c_.devices;
  const std::uint8_t sa = dc.imu_source_address;
  can_frame f{};
  switch (corrupt_sent_++ % 5) {
    case 0:  // a STATUS cut short
      f = vesc::encode_status1(dc.left_controller_id, {});
      f.len = 5;
      break;
    case 1:  // a STATUS_5 cut short
      f = vesc::encode_status5(dc.right_controller_id, {0, 12.0});
      f.len = 3;
      break;
    case 2:  // a packet balancerd has no use for (STATUS_6), whole
      f.can_id = CAN_EFF_FLAG | (58u << 8) | dc.left_controller_id;
      f.len = 8;
      break;
    case 3:  // an ARI cut short
      f = j1939::encode_angular_rate(dc.imu_rate_priority, sa, {});
      f.len = 4;
      break;
    default:  // an ACCS cut short
      f = j1939::encode_acceleration(dc.imu_accel_priority, sa, {0.0, 0.0, 9.81});
      f.len = 2;
      break;
  }
  return f;
}

std::uint16_t SimulatedRobot::encoder_counts() const noexcept {
  const double turns = c_.devices.encoder_sign * s_.motor_rad / (2.0 * std::numbers::pi);
  return static_cast<std::uint16_t>(
      static_cast<std::int64_t>(std::floor((turns - std::floor(turns)) * 16384.0)) & 0x3FFF);
}

EncoderLine SimulatedRobot::encoder_line() const noexcept {
  const std::int64_t t = time_ns();
  if (faults_.active(FaultKind::kEncoderZero, t) != nullptr) return EncoderLine::kStuckLow;
  if (faults_.active(FaultKind::kEncoderOne, t) != nullptr) return EncoderLine::kStuckHigh;
  if (faults_.active(FaultKind::kEncoderParity, t) != nullptr) return EncoderLine::kParity;
  if (faults_.active(FaultKind::kEncoderError, t) != nullptr) return EncoderLine::kErrorFlag;
  return EncoderLine::kHealthy;
}

}  // namespace balancer
