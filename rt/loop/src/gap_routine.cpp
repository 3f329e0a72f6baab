#include "balancer/rt/loop/gap_routine.hpp"

#include <limits>

namespace balancer {
namespace {

void log_step(EventLog& log, std::int64_t loop_ns, GapRoutineStep step, double x = 0.0) noexcept {
  log(loop_ns, LoopEvent::kGapRoutine, static_cast<std::int64_t>(step), x);
}

}  // namespace

GapRoutine::GapRoutine(const GapIdentifierParams& p, double period_s)
    : period_s_(period_s), gap_(p) {
  validate(dither_);
  result_.gap_rad = result_.plateau_gap_rad = result_.rebound_gap_rad =
      std::numeric_limits<double>::quiet_NaN();
}

void GapRoutine::start(bool allowed, std::int64_t loop_ns, EventLog& log) noexcept {
  if (running_) {
    log_step(log, loop_ns, GapRoutineStep::kBusy);
    return;
  }
  if (!allowed) {
    log_step(log, loop_ns, GapRoutineStep::kRefused);
    return;
  }
  gap_.reset();
  cycles_ = 0;
  running_ = true;
  state_ = GapRoutineState::kRunning;
  log_step(log, loop_ns, GapRoutineStep::kStarted);
}

void GapRoutine::abort(std::int64_t loop_ns, EventLog& log) noexcept {
  if (!running_) return;
  running_ = false;
  state_ = GapRoutineState::kAborted;
  log_step(log, loop_ns, GapRoutineStep::kAborted);
}

double GapRoutine::step(const Measurements& m, const EstimatedState& e, std::int64_t loop_ns,
                        EventLog& log) noexcept {
  if (!running_) return 0.0;
  const double dither = gap_dither_V(dither_, static_cast<double>(cycles_) * period_s_);
  if (dither == 0.0) {  // its duration is over
    running_ = false;
    state_ = GapRoutineState::kDone;
    result_ = gap_.estimate();
    log_step(log, loop_ns, GapRoutineStep::kDone, gap_.estimate().gap_rad);
    return 0.0;
  }
  gap_.update(
      {m.motor_angle_rad, m.gyro_rad_s, e.gyro_bias_rad_s, e.tilt_rad, e.wheel_rate_rad_s, dither});
  ++cycles_;
  return dither;
}

}  // namespace balancer
