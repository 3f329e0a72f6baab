#include "balancer/rt/loop/control_loop.hpp"

#include <algorithm>
#include <cmath>

#include "balancer/drivers/nanoseconds.hpp"

namespace balancer {

ControlLoop::ControlLoop(const Config& c, LoopDevices d, LoopControllers controllers, LogRing& log,
                         Telemetry* telemetry, const CyclicStats* timing, LoopHeartbeat* heartbeat)
    : c_(c),
      d_(d),
      log_(log, stats_.log_dropped),
      telemetry_(telemetry),
      timing_(timing),
      heartbeat_(heartbeat),
      health_(c.devices, c.control.period_s),
      estimator_(c.estimation),
      sm_(LoopRules{seconds_to_ns(c.rt.estimator_warmup_s), seconds_to_ns(c.rt.fault_resume_s),
                    c.rt.fall_tilt_rad, c.rt.start_tilt_rad, c.rt.resume_tilt_rad,
                    seconds_to_ns(c.rt.resume_settle_s), seconds_to_ns(c.rt.resume_min_balancing_s),
                    seconds_to_ns(c.rt.arm_timeout_s), c.telemetry.start_armed}),
      active_(controllers),
      gap_(gap_identifier_params(c), c.control.period_s),
      motors_(d.bus, d.left, d.right, c.devices.left_sign, c.devices.right_sign) {}

void ControlLoop::cycle(std::int64_t loop_ns) noexcept {
  if (recorder_ != nullptr) recorder_->mark(RecordKind::kCycle, loop_ns);
  if (stats_.cycles == 0) samples_.start(loop_ns);
  apply_commands(loop_ns);
  ++stats_.cycles;
  const CycleTime t = receive(loop_ns);
  check_devices(t);
  const Decision d = decide(t);
  if (d.drive) {
    command(d.m, t);
  } else {
    send_stop(t.loop_ns);
  }
  if (telemetry_ != nullptr) publish(t);
  if (heartbeat_ != nullptr) beat();
}

void ControlLoop::apply_commands(std::int64_t loop_ns) noexcept {
  if (telemetry_ == nullptr) return;
  if (telemetry_->estop.exchange(false, std::memory_order_acq_rel)) {
    if (recorder_ != nullptr) recorder_->mark(RecordKind::kEstop, loop_ns);
    apply({CommandKind::kEstop, active_.kind()}, loop_ns);
  }
  LoopCommand cmd;
  while (telemetry_->commands.pop(cmd)) {
    if (recorder_ != nullptr) recorder_->command(cmd);
    apply(cmd, loop_ns);
  }
}

void ControlLoop::apply(const LoopCommand& cmd, std::int64_t loop_ns) noexcept {
  ++stats_.commands_applied;
  const bool balancing = sm_.state() == LoopState::kBalancing;
  switch (cmd.kind) {  // e-stop and disarm take effect in this cycle: it sends the stops
    case CommandKind::kArm:
      note(sm_.command(LoopStateMachine::Command::kArm), loop_ns);
      return;
    case CommandKind::kDisarm:
      note(sm_.command(LoopStateMachine::Command::kDisarm), loop_ns);
      return;
    case CommandKind::kEstop:
      note(sm_.command(LoopStateMachine::Command::kEstop), loop_ns);
      return;
    case CommandKind::kIdentifyGap:
      gap_.start(balancing && active_.load_lqr_for(loop_ns, seconds_to_ns(1.0)), loop_ns, log_);
      return;
    case CommandKind::kSelectController:
      if (cmd.controller != active_.kind()) {
        gap_.abort(loop_ns, log_);
        active_.select(cmd.controller, balancing, loop_ns, estimator_);
      }
      log_(loop_ns, LoopEvent::kControllerSelected, static_cast<std::int64_t>(active_.kind()));
      return;
  }
}

// 1. Everything received since the last cycle; the bus's time after it.
CycleTime ControlLoop::receive(std::int64_t loop_ns) noexcept {
  stats_.unknown_frames += receive_frames(d_.bus, d_.imu, d_.left, d_.right);
  const CycleTime t{loop_ns, d_.bus.now_ns()};
  bus_watch_.note_link(d_.bus, loop_ns, log_);
  bus_watch_.note_error_level(d_.bus, loop_ns, log_);
  return t;
}

// 2. The encoder, the drivers' fault-code poll, and the faults only an arm clears: a driver's
// own, and a CAN interface that went down or away (however short: a controller that was
// unplugged may come back reset).
void ControlLoop::check_devices(CycleTime t) noexcept {
  health_.read_encoder(d_.encoder);
  // The request goes out before this cycle's commands: in a lockstep run the simulated VESC
  // then has it by the time it takes its command, and answers in the next period.
  if (health_.fault_poll_due(stats_.cycles)) {
    stats_.fault_requests += 2;
    stats_.send_failures += motors_.request_faults();
  }
  bus_watch_.note_link(d_.bus, t.loop_ns, log_);  // a request's send may be what found it gone
  const std::uint32_t latched = health_.driver_faults(health_devices(), t.loop_ns, log_) |
                                (d_.bus.link_up() ? 0u : std::uint32_t{kFaultCanLinkDown});
  if (latched != 0 && sm_.armed()) note(sm_.fault(latched, t.loop_ns), t.loop_ns);
}

// 3. and 4. No command from stale data; the estimate; what the state machine makes of both.
// Fallen, disarmed, e-stopped, a fault only an arm clears, stale, warming up: no drive.
ControlLoop::Decision ControlLoop::decide(CycleTime t) noexcept {
  if (!sm_.armed()) return {};
  const LoopStateMachine::AfterDevices devices =
      sm_.devices(health_.stale_devices(health_devices(), d_.bus, sm_.state(), t, log_), t.loop_ns);
  note(devices.transition, t.loop_ns);
  if (!sm_.armed()) return {};  // the arm expired just now
  if (!devices.estimate) {
    health_.stale_logged(sm_.state() != LoopState::kWaiting);
    ++stats_.stale_cycles;
    return {};
  }
  health_.stale_logged(false);
  if (devices.reset_estimator) estimator_.reset();
  Decision d;
  d.m = measurements(d_.imu, c_.devices, health_.motor_angle_rad());
  estimate_ = estimator_.update(d.m, motors_.drove());
  motors_.forget_drive();  // until a drive goes out this cycle
  if (!finite(estimate_)) {
    note_non_finite(t.loop_ns);
    return {};
  }
  const LoopStateMachine::AfterEstimate step = sm_.estimate(estimate_.tilt_rad, t.loop_ns);
  note(step.transition, t.loop_ns);
  follow(step, devices.reset_estimator, t.loop_ns);
  d.drive = step.drive;
  return d;
}

void ControlLoop::follow(const LoopStateMachine::AfterEstimate& step, bool estimator_reset,
                         std::int64_t loop_ns) noexcept {
  if (step.resumed || step.take_over || estimator_reset) {
    gap_.abort(loop_ns, log_);  // a routine runs on through none of these (they follow stops)
    active_.restart_clock(loop_ns);
  }
  if (step.resumed) active_.resume();
  if (step.take_over) {
    balancing_start_ns_ = loop_ns;
    active_.take_over();
  }
}

// 5. and 6. The controller's command, the gap routine's dither, and both duties sent; a
// non-finite number on the way stops instead.
void ControlLoop::command(const Measurements& m, CycleTime t) noexcept {
  ControlOutput out = active_.step(estimate_);
  if (!std::isfinite(out.voltage_V)) {  // before the dither's clamp could hide an infinity
    note_non_finite(t.loop_ns);
    send_stop(t.loop_ns);
    return;
  }
  const double limit = c_.control.voltage_limit_V;
  out.voltage_V =
      std::clamp(out.voltage_V + gap_.step(m, estimate_, t.loop_ns, log_), -limit, limit);
  const std::array<double, 2> duty = duty_for(out.voltage_V, d_.left, d_.right);
  if (!std::isfinite(duty[0]) || !std::isfinite(duty[1])) {
    note_non_finite(t.loop_ns);
    send_stop(t.loop_ns);
    return;
  }
  stats_.send_failures += motors_.drive(out, duty);
  if (motors_.drove()) count_balancing(t.loop_ns);  // not when a fatal signal closed the gate
}

void ControlLoop::count_balancing(std::int64_t loop_ns) noexcept {
  stats_.sensor_to_command.record_ns(d_.bus.now_ns() - d_.imu.rate_time_ns());
  ++stats_.balancing_cycles;
  if (loop_ns - balancing_start_ns_ < seconds_to_ns(1.0)) return;
  if (!stats_.tilt_seen) {
    stats_.tilt_min_rad = stats_.tilt_max_rad = estimate_.tilt_rad;
    stats_.tilt_seen = true;
  }
  stats_.tilt_min_rad = std::min(stats_.tilt_min_rad, estimate_.tilt_rad);
  stats_.tilt_max_rad = std::max(stats_.tilt_max_rad, estimate_.tilt_rad);
}

void ControlLoop::send_stop(std::int64_t loop_ns) noexcept {
  gap_.abort(loop_ns, log_);  // the routine runs only while the robot balances
  stats_.send_failures += motors_.stop();
}

// 7. What this cycle publishes: every state_decimation-th state, every diagnostics_every-th
// cycle's diagnostics.
void ControlLoop::publish(CycleTime t) noexcept {
  Telemetry& out = *telemetry_;
  out.loop_time_ns.store(t.loop_ns, std::memory_order_relaxed);
  const SampleSources s{sm_.state(),
                        active_.kind(),
                        stats_,
                        d_,
                        health_,
                        estimate_,
                        estimator_,
                        motors_,
                        gap_,
                        timing_,
                        recorder_ != nullptr ? recorder_->dropped() : 0};
  if ((stats_.cycles - 1) % static_cast<std::uint64_t>(out.state_decimation) == 0)
    out.state.push(samples_.state(s, t));
  if (stats_.cycles % static_cast<std::uint64_t>(out.diagnostics_every) == 0)
    out.diagnostics.push(samples_.diagnostics(s, t));
}

void ControlLoop::beat() noexcept {
  heartbeat_->state.store(static_cast<std::uint8_t>(sm_.state()), std::memory_order_relaxed);
  heartbeat_->unheard.store(health_.unheard_devices(health_devices()), std::memory_order_relaxed);
  heartbeat_->cycles.store(stats_.cycles, std::memory_order_relaxed);
}

void ControlLoop::note(const LoopTransition& t, std::int64_t loop_ns) noexcept {
  if (!t.happened) return;
  if (t.event == LoopEvent::kResumed) ++stats_.resumes;
  if (t.event == LoopEvent::kFault) stats_.fault_causes |= static_cast<std::uint32_t>(t.a);
  log_(loop_ns, t.event, t.a, t.x);
}

void ControlLoop::note_non_finite(std::int64_t loop_ns) noexcept {
  ++stats_.non_finite;
  note(sm_.fault(kFaultNonFinite, loop_ns), loop_ns);
}

void ControlLoop::stop(std::int64_t loop_ns) noexcept {
  if (recorder_ != nullptr) recorder_->mark(RecordKind::kStop, loop_ns);
  send_stop(loop_ns);
  log_(loop_ns, LoopEvent::kStopSent, 2);
}

void ControlLoop::note_overrun(std::int64_t loop_ns, std::int64_t missed) noexcept {
  if (recorder_ != nullptr) recorder_->mark(RecordKind::kOverrun, loop_ns, missed);
  // One log line per second at most, with the cycles missed since the last one.
  overruns_unlogged_ += missed;
  if (loop_ns - last_overrun_log_ns_ >= 1000000000LL) {
    log_(loop_ns, LoopEvent::kOverrun, overruns_unlogged_);
    overruns_unlogged_ = 0;
    last_overrun_log_ns_ = loop_ns;
  }
}

void ControlLoop::disarm_after_abnormal_exit(std::int64_t loop_ns) noexcept {
  if (recorder_ != nullptr) recorder_->mark(RecordKind::kStartDisarmed, loop_ns);
  (void)sm_.command(LoopStateMachine::Command::kDisarm);
  log_(loop_ns, LoopEvent::kStartedDisarmed);
}

}  // namespace balancer
