#include "balancer/rt/loop/events.hpp"

#include <cmath>

#include <spdlog/spdlog.h>

#include <chrono>

#include "balancer/control/controllers.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/rt/loop/loop_state_machine.hpp"

namespace balancer {
namespace {

std::string fault_causes(std::int64_t bits) {
  std::string s;
  for (const FaultCauseName& n : fault_cause_names()) {
    if ((bits & n.bit) != 0) s += std::string(s.empty() ? "" : ", ") + n.text;
  }
  return s.empty() ? "unknown" : s;
}

// kGapRoutine, by its step.
EventText describe_gap_routine(const LogRecord& r) {
  switch (static_cast<GapRoutineStep>(r.a)) {
    case GapRoutineStep::kStarted:
      return {"gap routine started: dithering the motors while balancing", false};
    case GapRoutineStep::kDone:
      if (!std::isfinite(r.x))
        return {"gap routine done without an estimate (too few plateau jumps or rebounds)", true};
      return {fmt::format("gap routine done: gap {:.4f} rad, motor side", r.x), false};
    case GapRoutineStep::kAborted:
      return {"gap routine aborted: the robot stopped balancing or the controller changed", true};
    case GapRoutineStep::kRefused:
      return {"gap routine refused: it runs only after 1 s of balancing with load-lqr", true};
    case GapRoutineStep::kBusy:
      return {"gap routine refused: one is running", true};
  }
  return {"gap routine: unknown step", true};
}

// The faults, what ends or refuses balancing until an arm, and the bus and drivers behind them.
EventText describe_fault(const LogRecord& r) {
  switch (r.event) {
    case LoopEvent::kFault:
      return {fmt::format("FAULT ({}): stop commands; {}", fault_causes(r.a),
                          r.x != 0.0 ? "resumes if fresh again soon and upright"
                                     : "balancing again only after an arm command"),
              true};
    case LoopEvent::kFaultLatched:
      return {fmt::format("fault after {} us, tilt {:.3f} rad: balancing again only after an arm "
                          "command",
                          r.a, r.x),
              true};
    case LoopEvent::kDriverFault:
      return {fmt::format("{} motor driver reports fault code {} ({})", r.a == 0 ? "left" : "right",
                          static_cast<int>(r.x), vesc::fault_name(static_cast<std::uint8_t>(r.x))),
              true};
    case LoopEvent::kCanLink:
      return {r.a != 0 ? "CAN interface back: socket reopened"
                       : "CAN interface down or gone: nothing reaches the motors; reopening its "
                         "socket every 100 ms",
              r.a == 0};
    case LoopEvent::kArmExpired:
      return {
          fmt::format("armed {:.1f} s ago and never balanced ({}): disarmed (rt.arm_timeout_s); "
                      "arm again",
                      static_cast<double>(r.a) / 1000.0,
                      r.x != 0.0 ? "devices stale" : "devices fresh, the robot not upright"),
          true};
    case LoopEvent::kStartedDisarmed:
      return {
          "the last run ended abnormally (crash, signal or watchdog): disarmed until an arm "
          "command, or until the operator clears the latch (balancerd --clear-latch)",
          true};
    default:
      break;
  }
  return {fmt::format("event {}", static_cast<int>(r.event)), true};
}

}  // namespace

EventText describe(const LogRecord& r) {
  switch (r.event) {
    case LoopEvent::kSensorsFresh:
      return {"all devices fresh: estimator warm-up, motors held at zero duty", false};
    case LoopEvent::kBalancing:
      return {"balancing", false};
    case LoopEvent::kResumed:
      return {fmt::format("devices fresh again after {} us: balancing resumed", r.a), false};
    case LoopEvent::kImuStale:
      return {fmt::format("IMU stale ({} us since the last angular rate): stop commands", r.a),
              true};
    case LoopEvent::kEncoderStale:
      return {fmt::format("encoder stale ({} failed reads in a row): stop commands", r.a), true};
    case LoopEvent::kMotorStale:
      return {fmt::format("{} motor status stale ({:.3f} s): stop commands",
                          r.a == 0 ? "left" : "right", r.x),
              true};
    case LoopEvent::kFell:
      return {fmt::format("fell: tilt {:.3f} rad; motors stopped", r.x), true};
    case LoopEvent::kOverrun:
      return {fmt::format("overruns: {} cycle(s) missed since the last report", r.a), true};
    case LoopEvent::kCanErrorLevel:
      return {fmt::format("CAN controller state changed to level {}", r.a), true};
    case LoopEvent::kStopSent:
      return {fmt::format("stop commands sent ({} frames)", r.a), false};
    case LoopEvent::kStarted:
      return {fmt::format("balancerd started (state every {} cycle(s))", r.a), false};
    case LoopEvent::kStopping:
      return {"balancerd stopping: zero duty", false};
    case LoopEvent::kArmed:
      return {r.a ? "armed: balancing once all devices are fresh" : "arm: already armed", false};
    case LoopEvent::kDisarmed:
      return {"disarmed: zero duty until armed", false};
    case LoopEvent::kEmergencyStop:
      return {"EMERGENCY STOP: zero duty, latched until armed", true};
    case LoopEvent::kControllerSelected:
      return {fmt::format("controller {} selected", to_string(static_cast<ControllerKind>(r.a))),
              false};
    case LoopEvent::kCommandRejected:
      return {fmt::format("command {} rejected", r.a), true};
    case LoopEvent::kCommandQueueFull:
      return {fmt::format("command {} rejected: the loop's command queue is full", r.a), true};
    case LoopEvent::kWaitingUpright:
      return {fmt::format("warm-up done; tilt {:.3f} rad: balancing starts once upright within "
                          "rt.start_tilt_rad",
                          r.x),
              false};
    case LoopEvent::kGapRoutine:
      return describe_gap_routine(r);
    case LoopEvent::kFault:
    case LoopEvent::kFaultLatched:
    case LoopEvent::kDriverFault:
    case LoopEvent::kCanLink:
    case LoopEvent::kArmExpired:
    case LoopEvent::kStartedDisarmed:
      return describe_fault(r);
  }
  return {fmt::format("event {}", static_cast<int>(r.event)), true};
}

LogThread::LogThread(LogRing& ring, spdlog::logger& logger, Sink sink)
    : ring_(ring), logger_(logger), sink_(std::move(sink)) {
  thread_ = std::thread([this] {
    while (running_.load(std::memory_order_relaxed)) {
      drain();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  pthread_setname_np(thread_.native_handle(), "balancerd-log");
}

LogThread::~LogThread() {
  running_ = false;
  thread_.join();
  drain();
}

void LogThread::drain() noexcept {
  LogRecord r;
  while (ring_.pop(r)) {
    try {
      const EventText e = describe(r);
      if (e.warning) {
        logger_.warn("[{:.3f}] {}", r.time_ns * 1e-9, e.text);
      } else {
        logger_.info("[{:.3f}] {}", r.time_ns * 1e-9, e.text);
      }
      if (sink_) sink_(r, e);
    } catch (...) {  // a log line that cannot be formatted must not end the process
    }
  }
}

}  // namespace balancer
