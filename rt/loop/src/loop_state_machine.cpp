#include "balancer/rt/loop/loop_state_machine.hpp"

#include <cmath>

namespace balancer {

std::span<const FaultCauseName> fault_cause_names() noexcept {
  static constexpr FaultCauseName kNames[] = {
      {kFaultImuStale, "imu_stale", "IMU stale"},
      {kFaultEncoderStale, "encoder_stale", "encoder stale"},
      {kFaultLeftMotorStale, "left_motor_stale", "left motor driver stale"},
      {kFaultRightMotorStale, "right_motor_stale", "right motor driver stale"},
      {kFaultNonFinite, "non_finite", "a non-finite estimate or command"},
      {kFaultLeftBattery, "left_battery", "left driver's battery reading missing or implausible"},
      {kFaultRightBattery, "right_battery",
       "right driver's battery reading missing or implausible"},
      {kFaultCanBusOff, "can_bus_off", "CAN bus-off"},
      {kFaultLeftDriver, "left_driver_fault", "left driver reports a fault"},
      {kFaultRightDriver, "right_driver_fault", "right driver reports a fault"},
      {kFaultLeftOverTemp, "left_over_temperature", "left driver over temperature"},
      {kFaultRightOverTemp, "right_over_temperature", "right driver over temperature"},
      {kFaultLeftHealthStale, "left_health_stale",
       "left driver's fault code or temperatures not heard"},
      {kFaultRightHealthStale, "right_health_stale",
       "right driver's fault code or temperatures not heard"},
      {kFaultCanLinkDown, "can_link_down", "the CAN interface is down or gone"},
      {kFaultLeftTempSensor, "left_temperature_sensor",
       "left driver's FET temperature implausibly cold (a broken sensor)"},
      {kFaultRightTempSensor, "right_temperature_sensor",
       "right driver's FET temperature implausibly cold (a broken sensor)"},
  };
  return kNames;
}

const char* to_string(LoopState s) noexcept {
  switch (s) {
    case LoopState::kWaiting:
      return "waiting";
    case LoopState::kWarmup:
      return "warmup";
    case LoopState::kBalancing:
      return "balancing";
    case LoopState::kFault:
      return "fault";
    case LoopState::kFallen:
      return "fallen";
    case LoopState::kDisarmed:
      return "disarmed";
    case LoopState::kEstop:
      return "estop";
  }
  return "?";
}

LoopStateMachine::LoopStateMachine(const LoopRules& r) noexcept
    : r_(r), state_(r.start_armed ? LoopState::kWaiting : LoopState::kDisarmed) {}

bool LoopStateMachine::armed() const noexcept {
  return state_ == LoopState::kWaiting || state_ == LoopState::kWarmup ||
         state_ == LoopState::kBalancing || (state_ == LoopState::kFault && fault_may_resume_);
}

LoopTransition LoopStateMachine::command(Command c) noexcept {
  switch (c) {
    case Command::kArm:
      if (armed()) {  // again while waiting or warming up: the arm's time starts over
        if (state_ == LoopState::kWaiting || state_ == LoopState::kWarmup) arm_unstamped_ = true;
        return {true, LoopEvent::kArmed, 0, 0.0};
      }
      state_ = LoopState::kWaiting;  // warm-up again once every device is fresh
      arm_unstamped_ = true;
      return {true, LoopEvent::kArmed, 1, 0.0};
    case Command::kDisarm:
      if (state_ == LoopState::kEstop) return {};  // an e-stop stays latched until armed
      state_ = LoopState::kDisarmed;
      return {true, LoopEvent::kDisarmed, 0, 0.0};
    case Command::kEstop:
      state_ = LoopState::kEstop;
      return {true, LoopEvent::kEmergencyStop, 0, 0.0};
  }
  return {};
}

LoopTransition LoopStateMachine::enter_fault(std::uint32_t causes, bool may_resume,
                                             std::int64_t now_ns) noexcept {
  state_ = LoopState::kFault;
  fault_start_ns_ = now_ns;
  fault_may_resume_ = may_resume;
  resume_pending_ = false;
  return {true, LoopEvent::kFault, static_cast<std::int64_t>(causes), may_resume ? 1.0 : 0.0};
}

LoopTransition LoopStateMachine::latch(double tilt_rad, std::int64_t now_ns) noexcept {
  fault_may_resume_ = false;
  resume_pending_ = false;
  return {true, LoopEvent::kFaultLatched, (now_ns - fault_start_ns_) / 1000, tilt_rad};
}

LoopTransition LoopStateMachine::fault(std::uint32_t causes, std::int64_t now_ns) noexcept {
  if (!armed()) return {};
  return enter_fault(causes, false, now_ns);
}

LoopStateMachine::AfterDevices LoopStateMachine::devices(std::uint32_t stale,
                                                         std::int64_t now_ns) noexcept {
  AfterDevices out;
  if (!armed()) return out;  // nothing but an arm changes these states
  if (arm_unstamped_) {
    arm_unstamped_ = false;
    armed_at_ns_ = now_ns;
  }
  if ((state_ == LoopState::kWaiting || state_ == LoopState::kWarmup) && r_.arm_timeout_ns > 0 &&
      now_ns - armed_at_ns_ > r_.arm_timeout_ns) {
    state_ = LoopState::kDisarmed;  // never balanced on this arm: withdrawn
    out.transition = {true, LoopEvent::kArmExpired, (now_ns - armed_at_ns_) / 1000000,
                      static_cast<double>(stale)};
    return out;
  }
  const bool window_open = now_ns - fault_start_ns_ <= r_.fault_resume_ns;
  if (stale != 0) {  // no command from stale data
    if (state_ == LoopState::kBalancing) {
      const bool may_resume = now_ns - balancing_since_ns_ >= r_.resume_min_balancing_ns;
      out.transition = enter_fault(stale, may_resume, now_ns);
    } else if (state_ == LoopState::kWarmup) {
      out.transition = enter_fault(stale, false, now_ns);
    } else if (state_ == LoopState::kFault) {
      resume_pending_ = false;  // stale again while settling: the settling starts over
      if (!window_open) out.transition = latch(0.0, now_ns);  // longer than a resume allows
    }
    return out;
  }
  if (state_ == LoopState::kWaiting) {
    state_ = LoopState::kWarmup;
    warmup_start_ns_ = now_ns;
    upright_wait_noted_ = false;
    out.reset_estimator = true;
    out.transition = {true, LoopEvent::kSensorsFresh, 0, 0.0};
  } else if (state_ == LoopState::kFault && !resume_pending_) {
    if (!window_open) {
      out.transition = latch(0.0, now_ns);
      return out;
    }
    resume_pending_ = true;  // fresh in time: settle, then estimate() decides on the tilt
    fresh_since_ns_ = now_ns;
  }
  out.estimate = true;
  return out;
}

LoopStateMachine::AfterEstimate LoopStateMachine::estimate(double tilt_rad,
                                                           std::int64_t now_ns) noexcept {
  AfterEstimate out;
  if (!armed()) return out;
  if (!std::isfinite(tilt_rad)) {
    out.transition = enter_fault(kFaultNonFinite, false, now_ns);
    return out;
  }
  const double tilt = std::abs(tilt_rad);
  if (state_ == LoopState::kWarmup) {
    if (now_ns - warmup_start_ns_ < r_.warmup_ns) return out;
    if (tilt <= r_.start_tilt_rad) {
      state_ = LoopState::kBalancing;
      balancing_since_ns_ = now_ns;
      out.take_over = true;
      out.transition = {true, LoopEvent::kBalancing, 0, tilt_rad};
    } else if (!upright_wait_noted_) {
      upright_wait_noted_ = true;
      out.transition = {true, LoopEvent::kWaitingUpright, 0, tilt_rad};
    }
    return out;
  }
  if (state_ == LoopState::kFault && resume_pending_) {
    if (tilt > r_.resume_tilt_rad) {
      out.transition = latch(tilt_rad, now_ns);
      return out;
    }
    if (now_ns - fresh_since_ns_ < r_.resume_settle_ns) return out;  // stops meanwhile
    resume_pending_ = false;
    state_ = LoopState::kBalancing;
    balancing_since_ns_ = now_ns;
    out.drive = true;
    out.resumed = true;
    out.transition = {true, LoopEvent::kResumed, (now_ns - fault_start_ns_) / 1000, tilt_rad};
    return out;
  }
  if (state_ != LoopState::kBalancing) return out;
  if (tilt > r_.fall_tilt_rad) {
    state_ = LoopState::kFallen;
    out.transition = {true, LoopEvent::kFell, 0, tilt_rad};
    return out;
  }
  out.drive = true;
  return out;
}

}  // namespace balancer
