#include "balancer/rt/loop_state_machine.hpp"

#include <cmath>

namespace balancer {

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
  return state_ != LoopState::kDisarmed && state_ != LoopState::kEstop &&
         state_ != LoopState::kFallen;
}

LoopTransition LoopStateMachine::command(Command c) noexcept {
  switch (c) {
    case Command::kArm:
      if (armed()) return {true, LoopEvent::kArmed, 0, 0.0};
      state_ = LoopState::kWaiting;  // warm-up again once every device is fresh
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

LoopStateMachine::AfterDevices LoopStateMachine::devices(bool fresh, std::int64_t now_ns) noexcept {
  if (!fresh) {  // no command from stale data
    if (state_ == LoopState::kWarmup || state_ == LoopState::kBalancing) {
      fault_from_balancing_ = state_ == LoopState::kBalancing;
      fault_start_ns_ = now_ns;
      state_ = LoopState::kFault;
    }
    return {};
  }
  AfterDevices out;
  out.estimate = true;
  // A fault that interrupted balancing for at most rt.fault_resume_s resumes it (the estimate is
  // still good and the robot still up); anything else starts over with a warm-up.
  if (state_ == LoopState::kFault && fault_from_balancing_ &&
      now_ns - fault_start_ns_ <= r_.fault_resume_ns) {
    state_ = LoopState::kBalancing;
    out.transition = {true, LoopEvent::kResumed, (now_ns - fault_start_ns_) / 1000, 0.0};
  } else if (state_ == LoopState::kWaiting || state_ == LoopState::kFault) {
    state_ = LoopState::kWarmup;
    warmup_start_ns_ = now_ns;
    out.reset_estimator = true;
    out.transition = {true, LoopEvent::kSensorsFresh, 0, 0.0};
  }
  return out;
}

LoopStateMachine::AfterEstimate LoopStateMachine::estimate(double tilt_rad,
                                                           std::int64_t now_ns) noexcept {
  AfterEstimate out;
  if (state_ == LoopState::kWarmup) {
    if (now_ns - warmup_start_ns_ >= r_.warmup_ns) {
      state_ = LoopState::kBalancing;
      out.take_over = true;
      out.transition = {true, LoopEvent::kBalancing, 0, 0.0};
    }
    return out;
  }
  if (std::abs(tilt_rad) > r_.fall_tilt_rad) {
    state_ = LoopState::kFallen;
    out.transition = {true, LoopEvent::kFell, 0, tilt_rad};
    return out;
  }
  out.drive = state_ == LoopState::kBalancing;
  return out;
}

}  // namespace balancer
