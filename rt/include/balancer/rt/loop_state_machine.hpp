#pragma once
// The states of balancerd's loop and every transition between them, as one pure class (vulp's
// spine StateMachine): the loop feeds it facts (commands, whether every device is fresh, the
// estimated tilt, the time) and does what it returns; no state changes anywhere else.
// Realtime: noexcept, no allocation, no I/O.

#include <cstdint>

#include "balancer/rt/events.hpp"

namespace balancer {

/// The numbers are State_.loop_state (dds_idl/msg/State.msg): append, never renumber.
enum class LoopState : std::uint8_t {
  kWaiting,    ///< armed, waiting for every device to be fresh
  kWarmup,     ///< estimator converging, zero duty
  kBalancing,  ///< the controller drives the motors
  kFault,      ///< stale data: zero duty
  kFallen,     ///< tilt beyond rt.fall_tilt_rad: zero duty until armed again
  kDisarmed,   ///< disarm command (or telemetry.commands.start_armed false): zero duty
  kEstop,      ///< emergency stop: zero duty, latched until armed
};
[[nodiscard]] const char* to_string(LoopState s) noexcept;

struct LoopRules {
  std::int64_t warmup_ns = 1000000000;       ///< rt.estimator_warmup_s
  std::int64_t fault_resume_ns = 100000000;  ///< rt.fault_resume_s
  double fall_tilt_rad = 0.8;                ///< rt.fall_tilt_rad
  bool start_armed = true;                   ///< telemetry.commands.start_armed
};

/// What a transition tells the log and the events topic (kind, value, measure as in LogRecord).
struct LoopTransition {
  bool happened = false;
  LoopEvent event = LoopEvent::kSensorsFresh;
  std::int64_t a = 0;
  double x = 0.0;
};

class LoopStateMachine {
 public:
  explicit LoopStateMachine(const LoopRules& r) noexcept;

  enum class Command : std::uint8_t { kArm, kDisarm, kEstop };
  /// An operator's command. Arm re-arms from disarmed, fallen or e-stop (to waiting; a = 1) and
  /// is a no-op otherwise (a = 0); disarm never clears an e-stop; e-stop always latches.
  LoopTransition command(Command c) noexcept;

  /// Phase 1 of a cycle, only while armed(): whether every device is fresh.
  struct AfterDevices {
    bool estimate = false;         ///< fresh: update the estimator (else stop the motors)
    bool reset_estimator = false;  ///< warm-up starts: reset it first
    LoopTransition transition;
  };
  AfterDevices devices(bool fresh, std::int64_t now_ns) noexcept;

  /// Phase 2, only after devices() said estimate: the estimated tilt.
  struct AfterEstimate {
    bool drive = false;      ///< the controller's command goes to the motors (else stop)
    bool take_over = false;  ///< balancing begins: reset the controller, hold the robot here
    LoopTransition transition;
  };
  AfterEstimate estimate(double tilt_rad, std::int64_t now_ns) noexcept;

  [[nodiscard]] LoopState state() const noexcept { return state_; }
  /// Not disarmed, e-stopped or fallen: the devices are watched (else stop, nothing else).
  [[nodiscard]] bool armed() const noexcept;

 private:
  LoopRules r_;
  LoopState state_;
  std::int64_t warmup_start_ns_ = 0;
  std::int64_t fault_start_ns_ = 0;
  bool fault_from_balancing_ = false;
};

}  // namespace balancer
