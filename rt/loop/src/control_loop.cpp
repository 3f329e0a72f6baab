#include "balancer/rt/loop/control_loop.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "balancer/control/control_input.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/drivers/nanoseconds.hpp"
#include "balancer/rt/realtime/cyclic.hpp"
#include "balancer/rt/realtime/emergency_stop.hpp"

namespace balancer {
namespace {

bool finite(const EstimatedState& e) noexcept {
  return std::isfinite(e.tilt_rad) && std::isfinite(e.tilt_rate_rad_s) &&
         std::isfinite(e.wheel_rad) && std::isfinite(e.wheel_rate_rad_s) &&
         std::isfinite(e.backlash.backlash_rad) && std::isfinite(e.load.tilt_rad) &&
         std::isfinite(e.load.tilt_rate_rad_s) && std::isfinite(e.load.wheel_rad) &&
         std::isfinite(e.load.wheel_rate_rad_s);
}

// Nothing received yet (stamp 0), too old, or from the future (a clock that went back: never a
// fresh device).
bool stale(std::int64_t stamp_ns, std::int64_t now_ns, std::int64_t timeout_ns) noexcept {
  const std::int64_t age = now_ns - stamp_ns;
  return stamp_ns == 0 || age < 0 || age > timeout_ns;
}

}  // namespace

ControllerSet::ControllerSet(const RobotParams& robot, const ControlConfig& control) {
  for (const ControllerKind k : kAllControllers)
    owned_[static_cast<std::size_t>(k)] = make_controller(k, robot, control);
}

LoopControllers ControllerSet::loop(ControllerKind active) const noexcept {
  LoopControllers lc;
  for (std::size_t i = 0; i < owned_.size(); ++i) lc.by_kind[i] = owned_[i].get();
  lc.active = active;
  return lc;
}

std::vector<can_filter> device_filters(const MotorDriver& left, const MotorDriver& right,
                                       const J1939Imu& imu) {
  std::vector<can_filter> out;
  for (const std::span<const can_filter> f : {left.filters(), right.filters(), imu.filters()})
    out.insert(out.end(), f.begin(), f.end());
  return out;
}

ControlLoop::ControlLoop(const Config& c, LoopDevices d, LoopControllers controllers, LogRing& log,
                         Telemetry* telemetry, const CyclicStats* timing, LoopHeartbeat* heartbeat)
    : c_(c),
      d_(d),
      controllers_(controllers.by_kind),
      active_(controllers.active),
      log_(log),
      telemetry_(telemetry),
      timing_(timing),
      heartbeat_(heartbeat),
      estimator_(c.estimation),
      gap_(gap_identifier_params(c)),
      sm_(LoopRules{seconds_to_ns(c.rt.estimator_warmup_s), seconds_to_ns(c.rt.fault_resume_s),
                    c.rt.fall_tilt_rad, c.rt.start_tilt_rad, c.rt.resume_tilt_rad,
                    seconds_to_ns(c.rt.resume_settle_s), seconds_to_ns(c.rt.resume_min_balancing_s),
                    seconds_to_ns(c.rt.arm_timeout_s), c.telemetry.start_armed}) {
  for (const ControllerKind k : kAllControllers) {
    if (controllers_[static_cast<std::size_t>(k)] == nullptr)
      throw std::invalid_argument(std::string("ControlLoop: no controller for ") + to_string(k));
  }
  validate(dither_);
  gap_result_.gap_rad = gap_result_.plateau_gap_rad = gap_result_.rebound_gap_rad =
      std::numeric_limits<double>::quiet_NaN();
  imu_timeout_ns_ = seconds_to_ns(c.devices.imu_timeout_s);
  status_timeout_ns_ = seconds_to_ns(c.devices.motor_status_timeout_s);
  battery_timeout_ns_ = seconds_to_ns(3.0 / c.devices.vesc_status5_hz);
  temp_timeout_ns_ = seconds_to_ns(3.0 / c.devices.vesc_status4_hz);
  poll_period_cycles_ = static_cast<std::uint64_t>(
      std::max(2.0, std::round(1.0 / (c.devices.fault_poll_hz * c.control.period_s))));
  // 3 of the polls as they go out (whole cycles), not of the configured rate.
  fault_answer_timeout_ns_ =
      3 * static_cast<std::int64_t>(poll_period_cycles_) * seconds_to_ns(c.control.period_s);
}

void ControlLoop::log(std::int64_t t, LoopEvent e, std::int64_t a, double x) noexcept {
  if (!log_.push({t, e, a, x})) ++stats_.log_dropped;
}

void ControlLoop::note(const LoopTransition& t, std::int64_t mono_ns) noexcept {
  if (!t.happened) return;
  if (t.event == LoopEvent::kResumed) ++stats_.resumes;
  if (t.event == LoopEvent::kFault) stats_.fault_causes |= static_cast<std::uint32_t>(t.a);
  log(mono_ns, t.event, t.a, t.x);
}

void ControlLoop::note_link(std::int64_t mono_ns) noexcept {
  if (d_.bus.link_up() == link_up_) return;
  link_up_ = d_.bus.link_up();
  log(mono_ns, LoopEvent::kCanLink, link_up_ ? 1 : 0);
}

void ControlLoop::send_stop() noexcept {
  abort_gap_routine();  // the routine runs only while the robot balances
  out_ = ControlOutput{};
  duty_ = {0.0, 0.0};
  drove_last_cycle_ = false;
  if (!d_.bus.send(d_.left.stop_command())) ++stats_.send_failures;
  if (!d_.bus.send(d_.right.stop_command())) ++stats_.send_failures;
}

void ControlLoop::abort_gap_routine() noexcept {
  if (!gap_routine_) return;
  gap_routine_ = false;
  gap_state_ = GapRoutineState::kAborted;
  log(now_ns_, LoopEvent::kGapRoutine, static_cast<std::int64_t>(GapRoutineStep::kAborted));
}

double ControlLoop::gap_routine_step(const Measurements& m, std::int64_t mono_ns) noexcept {
  if (!gap_routine_) return 0.0;
  const double dither =
      gap_dither_V(dither_, static_cast<double>(gap_cycles_) * c_.control.period_s);
  if (dither == 0.0) {  // its duration is over
    gap_routine_ = false;
    gap_state_ = GapRoutineState::kDone;
    gap_result_ = gap_.estimate();
    log(mono_ns, LoopEvent::kGapRoutine, static_cast<std::int64_t>(GapRoutineStep::kDone),
        gap_.estimate().gap_rad);
    return 0.0;
  }
  gap_.update({m.motor_angle_rad, m.gyro_rad_s, estimate_.gyro_bias_rad_s, estimate_.tilt_rad,
               estimate_.wheel_rate_rad_s, dither});
  ++gap_cycles_;
  return dither;
}

void ControlLoop::stop_non_finite(std::int64_t mono_ns) noexcept {
  ++stats_.non_finite;
  note(sm_.fault(kFaultNonFinite, mono_ns), mono_ns);
  send_stop();
}

void ControlLoop::stop(std::int64_t mono_ns) noexcept {
  if (recorder_ != nullptr) recorder_->mark(RecordKind::kStop, mono_ns);
  now_ns_ = mono_ns;
  send_stop();
  log(mono_ns, LoopEvent::kStopSent, 2);
}

void ControlLoop::note_overrun(std::int64_t mono_ns, std::int64_t missed) noexcept {
  if (recorder_ != nullptr) recorder_->mark(RecordKind::kOverrun, mono_ns, missed);
  // One log line per second at most, with the cycles missed since the last one.
  overruns_unlogged_ += missed;
  if (mono_ns - last_overrun_log_ns_ >= 1000000000LL) {
    log(mono_ns, LoopEvent::kOverrun, overruns_unlogged_);
    overruns_unlogged_ = 0;
    last_overrun_log_ns_ = mono_ns;
  }
}

std::uint32_t ControlLoop::stale_devices(std::int64_t mono_ns, std::int64_t rx_now_ns) noexcept {
  const DevicesConfig& dc = c_.devices;
  const LoopState state = sm_.state();
  const std::int64_t imu_stamp = std::min(d_.imu.rate_time_ns(), d_.imu.accel_time_ns());
  std::uint32_t causes = 0;
  if (stale(imu_stamp, rx_now_ns, imu_timeout_ns_)) {  // both PGNs: the older one counts
    if (!stale_logged_ && state != LoopState::kWaiting)
      log(mono_ns, LoopEvent::kImuStale, (rx_now_ns - imu_stamp) / 1000);
    causes |= kFaultImuStale;
  }
  if (!have_angle_ || encoder_failures_ >= dc.encoder_max_failures) {
    if (!stale_logged_ && state != LoopState::kWaiting)
      log(mono_ns, LoopEvent::kEncoderStale, encoder_failures_);
    causes |= kFaultEncoderStale;
  }
  // Bus-off: the controller sends nothing, stops included, until it restarts.
  if (d_.bus.errors().level == CanErrorState::Level::kBusOff) causes |= kFaultCanBusOff;
  const MotorDriver* motors[2] = {&d_.left, &d_.right};
  const std::uint32_t motor_bits[2] = {kFaultLeftMotorStale, kFaultRightMotorStale};
  const std::uint32_t battery_bits[2] = {kFaultLeftBattery, kFaultRightBattery};
  const std::uint32_t health_bits[2] = {kFaultLeftHealthStale, kFaultRightHealthStale};
  for (int i = 0; i < 2; ++i) {
    const MotorStatus& m = motors[i]->status();
    if (stale(m.last_status_ns, rx_now_ns, status_timeout_ns_)) {
      if (!stale_logged_ && state != LoopState::kWaiting)
        log(mono_ns, LoopEvent::kMotorStale, i, (rx_now_ns - m.last_status_ns) * 1e-9);
      causes |= motor_bits[i];
    }
    // Each driver's own battery reading: present, recent and plausible, or no duty from it.
    if (stale(m.last_input_V_ns, rx_now_ns, battery_timeout_ns_) ||
        !(m.input_V >= dc.battery_min_V && m.input_V <= dc.battery_max_V)) {
      causes |= battery_bits[i];
    }
    // Its health: a recent answer with its fault code, and recent temperatures.
    if (stale(m.last_fault_ns, rx_now_ns, fault_answer_timeout_ns_) ||
        stale(m.last_temp_ns, rx_now_ns, temp_timeout_ns_)) {
      causes |= health_bits[i];
    }
  }
  return causes;
}

std::uint32_t ControlLoop::driver_faults(std::int64_t mono_ns) noexcept {
  const MotorDriver* motors[2] = {&d_.left, &d_.right};
  const std::uint32_t fault_bits[2] = {kFaultLeftDriver, kFaultRightDriver};
  const std::uint32_t heat_bits[2] = {kFaultLeftOverTemp, kFaultRightOverTemp};
  const std::uint32_t cold_bits[2] = {kFaultLeftTempSensor, kFaultRightTempSensor};
  std::uint32_t faults = 0;
  for (int i = 0; i < 2; ++i) {
    const MotorStatus& m = motors[i]->status();
    if (m.fault_code != fault_logged_[i]) {  // each new code once, its clearing too
      fault_logged_[i] = m.fault_code;
      if (m.fault_code != 0) log(mono_ns, LoopEvent::kDriverFault, i, m.fault_code);
    }
    if (m.fault_code != 0) faults |= fault_bits[i];
    // A reading that is not a number is not a temperature below the limit.
    if (m.last_temp_ns != 0 && !(m.fet_temp_C <= c_.devices.fet_temp_max_C)) faults |= heat_bits[i];
    if (m.last_temp_ns != 0 && m.fet_temp_C < c_.devices.fet_temp_min_C) faults |= cold_bits[i];
  }
  return faults;
}

void ControlLoop::poll_driver_faults() noexcept {
  // Both at once, from the first cycle on: each answer is one frame that names its driver.
  if ((stats_.cycles - 1) % poll_period_cycles_ != 0) return;
  for (MotorDriver* m : {&d_.left, &d_.right}) {
    ++stats_.fault_requests;
    if (!d_.bus.send(m->fault_request())) ++stats_.send_failures;
  }
}

void ControlLoop::disarm_after_abnormal_exit(std::int64_t mono_ns) noexcept {
  if (recorder_ != nullptr) recorder_->mark(RecordKind::kStartDisarmed, mono_ns);
  (void)sm_.command(LoopStateMachine::Command::kDisarm);
  log(mono_ns, LoopEvent::kStartedDisarmed);
}

double ControlLoop::battery_V() const noexcept {
  return std::min(d_.left.status().input_V, d_.right.status().input_V);  // for the state topic
}

void ControlLoop::cycle(std::int64_t mono_ns) noexcept {
  if (recorder_ != nullptr) recorder_->mark(RecordKind::kCycle, mono_ns);
  if (stats_.cycles == 0) first_cycle_ns_ = last_diagnostics_ns_ = mono_ns;
  now_ns_ = mono_ns;
  apply_commands(mono_ns);
  control(mono_ns);
  if (telemetry_ != nullptr) publish(mono_ns, rx_now_ns_);
  if (heartbeat_ != nullptr) {
    heartbeat_->state.store(static_cast<std::uint8_t>(sm_.state()), std::memory_order_relaxed);
    heartbeat_->unheard.store(unheard_devices(), std::memory_order_relaxed);
    heartbeat_->cycles.store(stats_.cycles, std::memory_order_relaxed);
  }
}

std::uint32_t ControlLoop::unheard_devices() const noexcept {
  const auto driver = [](const MotorStatus& m, std::uint32_t status, std::uint32_t temp,
                         std::uint32_t input, std::uint32_t fault) {
    return (m.last_status_ns == 0 ? status : 0u) | (m.last_temp_ns == 0 ? temp : 0u) |
           (m.last_input_V_ns == 0 ? input : 0u) | (m.last_fault_ns == 0 ? fault : 0u);
  };
  using namespace unheard;
  return (d_.imu.rate_time_ns() == 0 ? kImuRate : 0u) |
         (d_.imu.accel_time_ns() == 0 ? kImuAccel : 0u) | (have_angle_ ? 0u : kEncoder) |
         driver(d_.left.status(), kLeftStatus, kLeftTemp, kLeftInput, kLeftFault) |
         driver(d_.right.status(), kRightStatus, kRightTemp, kRightInput, kRightFault);
}

void ControlLoop::apply_commands(std::int64_t mono_ns) noexcept {
  if (telemetry_ == nullptr) return;
  if (telemetry_->estop.exchange(false, std::memory_order_acq_rel)) {
    if (recorder_ != nullptr) recorder_->mark(RecordKind::kEstop, mono_ns);
    apply({CommandKind::kEstop, active_}, mono_ns);
  }
  LoopCommand cmd;
  while (telemetry_->commands.pop(cmd)) {
    if (recorder_ != nullptr) recorder_->command(cmd);
    apply(cmd, mono_ns);
  }
}

void ControlLoop::apply(const LoopCommand& cmd, std::int64_t mono_ns) noexcept {
  ++stats_.commands_applied;
  switch (cmd.kind) {  // e-stop and disarm take effect in this cycle: control() sends the stops
    case CommandKind::kArm:
      note(sm_.command(LoopStateMachine::Command::kArm), mono_ns);
      return;
    case CommandKind::kDisarm:
      note(sm_.command(LoopStateMachine::Command::kDisarm), mono_ns);
      return;
    case CommandKind::kEstop:
      note(sm_.command(LoopStateMachine::Command::kEstop), mono_ns);
      return;
    case CommandKind::kIdentifyGap:
      if (gap_routine_) {
        log(mono_ns, LoopEvent::kGapRoutine, static_cast<std::int64_t>(GapRoutineStep::kBusy));
        return;
      }
      // As the identifier was tested (docs/results.md): after 1 s of load-lqr balancing.
      if (sm_.state() != LoopState::kBalancing || load_lqr_since_ns_ < 0 ||
          mono_ns - load_lqr_since_ns_ < seconds_to_ns(1.0)) {
        log(mono_ns, LoopEvent::kGapRoutine, static_cast<std::int64_t>(GapRoutineStep::kRefused));
        return;
      }
      gap_.reset();
      gap_cycles_ = 0;
      gap_routine_ = true;
      gap_state_ = GapRoutineState::kRunning;
      log(mono_ns, LoopEvent::kGapRoutine, static_cast<std::int64_t>(GapRoutineStep::kStarted));
      return;
    case CommandKind::kSelectController:
      if (cmd.controller != active_) {
        abort_gap_routine();
        active_ = cmd.controller;
        load_lqr_since_ns_ =
            active_ == ControllerKind::kLoadLqr && sm_.state() == LoopState::kBalancing ? mono_ns
                                                                                        : -1;
        controllers_[static_cast<std::size_t>(active_)]->reset();  // no stale integrator
        // Its estimate from the main one: the load side's tilt cannot follow another
        // controller's rattle (estimation/load_observer.hpp).
        if (active_ == ControllerKind::kLoadLqr) estimator_.reseed_load();
        hold_here_ = true;
      }
      log(mono_ns, LoopEvent::kControllerSelected, static_cast<std::int64_t>(active_));
      return;
  }
}

void ControlLoop::control(std::int64_t mono_ns) noexcept {
  ++stats_.cycles;
  // 1. Everything received since the last cycle.
  std::array<RxFrame, CanBus::kMaxBatch> rx;
  for (std::size_t n; (n = d_.bus.receive(rx)) > 0;) {
    for (std::size_t i = 0; i < n; ++i) {
      const can_frame& f = rx[i].frame;
      const std::int64_t t = rx[i].rx_time_ns;
      if (!d_.imu.on_frame(f, t) && !d_.left.on_frame(f, t) && !d_.right.on_frame(f, t))
        ++stats_.unknown_frames;
    }
    if (n < rx.size()) break;
  }
  rx_now_ns_ = d_.bus.now_ns();  // after the receive: no stamp is later than it
  note_link(mono_ns);
  if (d_.bus.errors().level != can_level_) {
    can_level_ = d_.bus.errors().level;
    log(mono_ns, LoopEvent::kCanErrorLevel, static_cast<std::int64_t>(can_level_));
  }
  // 2. The encoder, over SPI.
  const As5047pEncoder::Reading enc = d_.encoder.read();
  if (enc.valid) {
    encoder_failures_ = 0;
    motor_angle_rad_ = c_.devices.encoder_sign * enc.angle_rad;
    have_angle_ = true;
  } else {
    ++encoder_failures_;
  }

  // The request goes out before this cycle's commands: in a lockstep run the simulated VESC
  // then has it by the time it takes its command, and answers in the next period.
  poll_driver_faults();
  note_link(mono_ns);  // a request's send may be what found the link gone: named before its fault
  // A driver's own fault, and a CAN interface that went down or away (however short: a
  // controller that was unplugged may come back reset), are faults only an arm clears.
  const std::uint32_t latched =
      driver_faults(mono_ns) | (d_.bus.link_up() ? 0u : std::uint32_t{kFaultCanLinkDown});
  if (latched != 0 && sm_.armed()) note(sm_.fault(latched, mono_ns), mono_ns);

  if (!sm_.armed()) {  // fallen, disarmed, e-stopped or a fault only an arm clears: zero duty
    send_stop();
    return;
  }
  // 3. No command from stale data: stop.
  const LoopStateMachine::AfterDevices devices =
      sm_.devices(stale_devices(mono_ns, rx_now_ns_), mono_ns);
  note(devices.transition, mono_ns);
  if (!sm_.armed()) {  // the arm expired just now
    send_stop();
    return;
  }
  if (!devices.estimate) {
    stale_logged_ = sm_.state() != LoopState::kWaiting;
    ++stats_.stale_cycles;
    send_stop();
    return;
  }
  stale_logged_ = false;
  if (devices.reset_estimator) estimator_.reset();
  // 4. Estimate, from the newest IMU sample (held if none arrived this cycle) and the encoder.
  const DevicesConfig& dc = c_.devices;
  Measurements m;
  m.accel_x_mps2 = dc.imu_forward_sign * d_.imu.acceleration().longitudinal_mps2;
  m.accel_z_mps2 = dc.imu_up_sign * d_.imu.acceleration().vertical_mps2;
  m.gyro_rad_s = dc.imu_pitch_rate_sign * d_.imu.rate().pitch_rad_s;
  m.motor_angle_rad = motor_angle_rad_;
  estimate_ = estimator_.update(m, drove_last_cycle_);
  drove_last_cycle_ = false;  // until a drive goes out below
  if (!finite(estimate_)) {   // a NaN or infinity never reaches a frame, nor the controller
    stop_non_finite(mono_ns);
    return;
  }

  const LoopStateMachine::AfterEstimate step = sm_.estimate(estimate_.tilt_rad, mono_ns);
  note(step.transition, mono_ns);
  if (step.resumed || step.take_over || devices.reset_estimator) {
    abort_gap_routine();  // a routine runs on through none of these (they follow stops anyway)
    load_lqr_since_ns_ = active_ == ControllerKind::kLoadLqr ? mono_ns : -1;
  }
  if (step.resumed) controllers_[static_cast<std::size_t>(active_)]->reset();
  if (step.take_over) {
    balancing_start_ns_ = mono_ns;
    controllers_[static_cast<std::size_t>(active_)]->reset();
    hold_here_ = true;
  }
  if (!step.drive) {  // warming up, or fallen
    send_stop();
    return;
  }
  // 5. Control and command: duty = u / V_battery, each VESC's own reading of its input voltage
  // (checked present, recent and plausible above).
  if (hold_here_) {
    wheel_origin_rad_ = estimate_.wheel_rad;
    load_wheel_origin_rad_ = estimate_.load.wheel_rad;
    hold_here_ = false;
  }
  ControlOutput out = controllers_[static_cast<std::size_t>(active_)]->step(
      control_input(estimate_, wheel_origin_rad_, load_wheel_origin_rad_));
  if (!std::isfinite(out.voltage_V)) {  // before the dither's clamp could hide an infinity
    stop_non_finite(mono_ns);
    return;
  }
  const double limit = c_.control.voltage_limit_V;
  out.voltage_V = std::clamp(out.voltage_V + gap_routine_step(m, mono_ns), -limit, limit);
  const std::array<double, 2> duty = {out.voltage_V / d_.left.status().input_V,
                                      out.voltage_V / d_.right.status().input_V};
  if (!std::isfinite(duty[0]) || !std::isfinite(duty[1])) {
    stop_non_finite(mono_ns);
    return;
  }
  out_ = out;
  duty_ = duty;
  {
    const DriveGate gate;  // closed by a fatal signal's handler: its stops are the last frames
    if (!gate.open()) return;
    const bool sent_left = d_.bus.send(d_.left.duty_command(dc.left_sign * duty[0]));
    const bool sent_right = d_.bus.send(d_.right.duty_command(dc.right_sign * duty[1]));
    stats_.send_failures += (sent_left ? 0 : 1) + (sent_right ? 0 : 1);
    drove_last_cycle_ = true;
  }
  stats_.sensor_to_command.record_ns(d_.bus.now_ns() - d_.imu.rate_time_ns());
  ++stats_.balancing_cycles;
  if (mono_ns - balancing_start_ns_ >= seconds_to_ns(1.0)) {
    if (!stats_.tilt_seen) {
      stats_.tilt_min_rad = stats_.tilt_max_rad = estimate_.tilt_rad;
      stats_.tilt_seen = true;
    }
    stats_.tilt_min_rad = std::min(stats_.tilt_min_rad, estimate_.tilt_rad);
    stats_.tilt_max_rad = std::max(stats_.tilt_max_rad, estimate_.tilt_rad);
  }
}

void ControlLoop::publish(std::int64_t mono_ns, std::int64_t rx_now_ns) noexcept {
  Telemetry& t = *telemetry_;
  t.loop_time_ns.store(mono_ns, std::memory_order_relaxed);
  const DevicesConfig& dc = c_.devices;
  if ((stats_.cycles - 1) % static_cast<std::uint64_t>(t.state_decimation) == 0) {
    StateSample s = state_sample(estimate_, motor_angle_rad_, out_);
    s.stamp_ns = mono_ns;
    s.sequence = state_sequence_++;
    s.controller = static_cast<std::uint8_t>(active_);
    s.loop_state = static_cast<std::uint8_t>(sm_.state());
    s.duty_left = dc.left_sign * duty_[0];
    s.duty_right = dc.right_sign * duty_[1];
    s.current_left_A = d_.left.status().current_A;
    s.current_right_A = d_.right.status().current_A;
    s.battery_V = battery_V();
    t.state.push(s);
  }
  if (stats_.cycles % static_cast<std::uint64_t>(t.diagnostics_every) != 0) return;
  DiagnosticsSample g;
  g.stamp_ns = mono_ns;
  g.sequence = diagnostics_sequence_++;
  g.loop_state = static_cast<std::uint8_t>(sm_.state());
  g.cycles = stats_.cycles;
  const double elapsed = (mono_ns - first_cycle_ns_) * 1e-9;
  g.rate_hz = elapsed > 0.0 ? (stats_.cycles - 1) / elapsed : 0.0;
  if (timing_ != nullptr) {  // percentiles since start; cheap: the walk stops at the percentile
    g.overruns = timing_->overruns;
    g.latency_p50_us = timing_->wake.percentile_us(0.5);
    g.latency_p99_us = timing_->wake.percentile_us(0.99);
    g.latency_max_us = timing_->wake.max_us();
    g.compute_p50_us = timing_->compute.percentile_us(0.5);
    g.compute_p99_us = timing_->compute.percentile_us(0.99);
    g.compute_max_us = timing_->compute.max_us();
  }
  const auto age = [rx_now_ns](std::int64_t t_ns) {
    return t_ns == 0 ? -1.0 : (rx_now_ns - t_ns) * 1e-9;
  };
  g.imu_age_s = age(d_.imu.rate_time_ns());
  g.left_status_age_s = age(d_.left.status().last_status_ns);
  g.right_status_age_s = age(d_.right.status().last_status_ns);
  g.encoder_failures = static_cast<std::uint32_t>(encoder_failures_);
  g.encoder_parity_errors = d_.encoder.counters().parity_errors;
  const CanCounters& cc = d_.bus.counters();
  g.can_rx_frames = cc.rx_frames;
  g.can_tx_frames = cc.tx_frames;
  g.can_kernel_drops = cc.kernel_drops;
  g.can_tx_enobufs = cc.tx_enobufs;
  g.can_error_frames = d_.bus.errors().error_frames;
  g.can_error_level = static_cast<std::uint8_t>(d_.bus.errors().level);
  const std::uint64_t bits = d_.bus.load().bits();
  const double window = (mono_ns - last_diagnostics_ns_) * 1e-9;
  g.bus_load =
      window > 0.0 ? (bits - last_bus_bits_) / (d_.bus.load().bitrate_bps() * window) : 0.0;
  last_bus_bits_ = bits;
  last_diagnostics_ns_ = mono_ns;
  g.log_records_dropped = stats_.log_dropped;
  g.record_dropped = recorder_ != nullptr ? recorder_->dropped() : 0;
  g.unknown_frames = stats_.unknown_frames;
  g.send_failures = stats_.send_failures;
  g.can_rx_errors = cc.rx_errors;
  g.can_rx_short = cc.rx_short;
  g.can_tx_eagain = cc.tx_eagain;
  g.can_tx_errors = cc.tx_errors;
  const As5047pEncoder::Counters& ec = d_.encoder.counters();
  g.encoder_transfer_failures = ec.transfer_failures;
  g.encoder_error_flags = ec.error_flags;
  g.encoder_stuck_replies = ec.stuck_replies;
  g.non_finite_cycles = stats_.non_finite;
  g.imu_rejected_frames = d_.imu.counters().rejected;
  g.motor_rejected_frames = d_.left.status().rejected_frames + d_.right.status().rejected_frames;
  g.fault_requests = stats_.fault_requests;
  g.left_fault_code = d_.left.status().fault_code;
  g.right_fault_code = d_.right.status().fault_code;
  g.left_fet_temp_c = d_.left.status().fet_temp_C;
  g.right_fet_temp_c = d_.right.status().fet_temp_C;
  g.fault_causes = stats_.fault_causes;
  g.can_link_downs = cc.link_downs;
  g.can_reopens = cc.reopens;
  g.can_reopen_attempts = cc.reopen_attempts;
  g.can_discarded_at_start = cc.discarded_at_start;
  g.can_kernel_drops_at_start = cc.kernel_drops_at_start;
  g.kalman_gated_updates = estimator_.gated_updates();
  g.load_kalman_gated_updates = estimator_.load_gated_updates();
  const MotorStatus& left = d_.left.status();
  const MotorStatus& right = d_.right.status();
  g.left_fault_age_s = age(left.last_fault_ns);
  g.right_fault_age_s = age(right.last_fault_ns);
  g.left_temp_age_s = age(left.last_temp_ns);
  g.right_temp_age_s = age(right.last_temp_ns);
  g.left_battery_v = left.input_V;
  g.right_battery_v = right.input_V;
  g.left_battery_age_s = age(left.last_input_V_ns);
  g.right_battery_age_s = age(right.last_input_V_ns);
  g.gap_estimate_rad = gap_result_.gap_rad;
  g.gap_method = static_cast<std::uint8_t>(gap_result_.method);
  g.gap_measurements = static_cast<std::uint32_t>(gap_result_.plateau_jumps + gap_result_.rebounds);
  g.gap_routine = static_cast<std::uint8_t>(gap_state_);
  g.gap_routine_s = gap_state_ == GapRoutineState::kNever ? 0.0 : gap_.estimate().dither_s;
  t.diagnostics.push(g);
}

}  // namespace balancer
