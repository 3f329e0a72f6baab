#pragma once
// The states of balancerd's loop and every transition between them, as one pure class (vulp's
// spine StateMachine): the loop feeds it facts (commands, whether every device is fresh, the
// estimated tilt, the time) and does what it returns; no state changes anywhere else.
// Realtime: noexcept, no allocation, no I/O.

#include <cstdint>
#include <span>

#include "balancer/rt/loop/events.hpp"

namespace balancer {

/// The numbers are State_.loop_state (State.msg's constants, dds_idl/src/dds_topics.cpp): append,
/// never renumber.
enum class LoopState : std::uint8_t {
  kWaiting,    ///< armed, waiting for every device to be fresh
  kWarmup,     ///< estimator converging, zero duty; then upright within rt.start_tilt_rad
  kBalancing,  ///< the controller drives the motors
  kFault,      ///< zero duty; resumes only after a short stale spell while balancing, else armed
  kFallen,     ///< tilt beyond rt.fall_tilt_rad: zero duty until armed again
  kDisarmed,   ///< disarm command, start_armed false, an abnormal last exit, or an arm expired
  kEstop,      ///< emergency stop: zero duty, latched until armed
};
[[nodiscard]] const char* to_string(LoopState s) noexcept;

/// Why the loop is in FAULT (LoopEvent::kFault's a): bits, several at once.
enum FaultCause : std::uint32_t {
  kFaultImuStale = 1u << 0,
  kFaultEncoderStale = 1u << 1,
  kFaultLeftMotorStale = 1u << 2,
  kFaultRightMotorStale = 1u << 3,
  kFaultNonFinite = 1u << 4,     ///< a NaN or infinity in the estimate or the command
  kFaultLeftBattery = 1u << 5,   ///< the left driver's battery reading missing, old or implausible
  kFaultRightBattery = 1u << 6,  ///< the same, right
  kFaultCanBusOff = 1u << 7,     ///< the CAN controller went bus-off: nothing reaches the motors
  kFaultLeftDriver = 1u << 8,    ///< the left driver reports a fault of its own (VESC fault code)
  kFaultRightDriver = 1u << 9,
  kFaultLeftOverTemp = 1u << 10,  ///< the left driver's FETs above devices.motors.fet_temp_max_C
  kFaultRightOverTemp = 1u << 11,
  kFaultLeftHealthStale = 1u << 12,  ///< no recent fault-code answer or temperatures from it
  kFaultRightHealthStale = 1u << 13,
  kFaultCanLinkDown = 1u << 14,  ///< the CAN interface went down or away (needs an arm)
  /// The left driver's FET temperature below fet_temp_min_C: a broken sensor, which would hide
  /// real heat
  kFaultLeftTempSensor = 1u << 15,
  kFaultRightTempSensor = 1u << 16,
};
/// Each cause's name: id for files (the exit summary), text for people (the log and events).
struct FaultCauseName {
  std::uint32_t bit;
  const char* id;
  const char* text;
};
[[nodiscard]] std::span<const FaultCauseName> fault_cause_names() noexcept;

struct LoopRules {
  std::int64_t warmup_ns = 1000000000;                ///< rt.estimator_warmup_s
  std::int64_t fault_resume_ns = 100000000;           ///< rt.fault_resume_s
  double fall_tilt_rad = 0.8;                         ///< rt.fall_tilt_rad
  double start_tilt_rad = 0.15;                       ///< rt.start_tilt_rad
  double resume_tilt_rad = 0.2;                       ///< rt.resume_tilt_rad
  std::int64_t resume_settle_ns = 10000000;           ///< rt.resume_settle_s: fresh this long first
  std::int64_t resume_min_balancing_ns = 1000000000;  ///< rt.resume_min_balancing_s
  std::int64_t arm_timeout_ns = 30000000000;          ///< rt.arm_timeout_s; 0: never
  bool start_armed = true;  ///< telemetry.commands.start_armed, and no abnormal last exit
};

/// What a transition tells the log and the events topic (kind, value, measure as in LogRecord).
struct LoopTransition {
  bool happened = false;
  LoopEvent event = LoopEvent::kSensorsFresh;
  std::int64_t a = 0;
  double x = 0.0;
};

/// The rules (every state but balancing sends stop commands; the loop sends what it is told):
/// - Balancing starts only from an arm (or the start), after every device has been fresh for the
///   warm-up, and only while the robot is upright within start_tilt_rad. An arm that has not led
///   to balancing within arm_timeout_ns (counted from the first cycle after it; an arm while
///   waiting or warming up starts the count over) disarms.
/// - A stale device while balancing is a fault that resumes by itself only if balancing had
///   lasted resume_min_balancing_ns (a flapping device cannot resume again and again), every
///   device is fresh again within fault_resume_s and stays fresh for resume_settle_ns (the
///   estimator runs meanwhile, the motors get stops), and the tilt is then within
///   resume_tilt_rad; the controller starts over, the wheel's origin is kept. Any other
///   fault (stale during the warm-up, too long, too tilted, non-finite numbers) and a fall stay
///   until an arm command; a restart of balancerd is the other way back.
class LoopStateMachine {
 public:
  explicit LoopStateMachine(const LoopRules& r) noexcept;

  enum class Command : std::uint8_t { kArm, kDisarm, kEstop };
  /// An operator's command. Arm re-arms from disarmed, fallen, e-stop or a fault that cannot
  /// resume (to waiting; a = 1) and is a no-op while armed (a = 0); disarm never clears an
  /// e-stop; e-stop always latches.
  LoopTransition command(Command c) noexcept;

  /// Phase 1 of a cycle, only while armed(): which devices are stale (FaultCause bits).
  struct AfterDevices {
    bool estimate = false;         ///< fresh: update the estimator (else stop the motors)
    bool reset_estimator = false;  ///< warm-up starts: reset it first
    LoopTransition transition;
  };
  AfterDevices devices(std::uint32_t stale, std::int64_t now_ns) noexcept;
  AfterDevices devices(bool, std::int64_t) = delete;  ///< a bool would read as a cause

  /// Phase 2, only after devices() said estimate: the estimated tilt.
  struct AfterEstimate {
    bool drive = false;      ///< the controller's command goes to the motors (else stop)
    bool take_over = false;  ///< balancing begins: reset the controller, hold the robot here
    bool resumed = false;    ///< balancing resumes: reset the controller, keep the wheel origin
    LoopTransition transition;
  };
  AfterEstimate estimate(double tilt_rad, std::int64_t now_ns) noexcept;

  /// A fault that only an arm clears (a non-finite command, a driver's own fault or heat), from
  /// any armed state. a = the causes.
  LoopTransition fault(std::uint32_t causes, std::int64_t now_ns) noexcept;

  [[nodiscard]] LoopState state() const noexcept { return state_; }
  /// Waiting, warming up, balancing, or in a fault that may still resume: the devices are
  /// watched. Anything else sends stop commands and waits for an arm.
  [[nodiscard]] bool armed() const noexcept;

 private:
  LoopTransition enter_fault(std::uint32_t causes, bool may_resume, std::int64_t now_ns) noexcept;
  LoopTransition latch(double tilt_rad, std::int64_t now_ns) noexcept;

  LoopRules r_;
  LoopState state_;
  std::int64_t warmup_start_ns_ = 0;
  bool upright_wait_noted_ = false;
  bool arm_unstamped_ = true;  ///< armed since the last devices(): its time is that call's
  std::int64_t armed_at_ns_ = 0;
  std::int64_t balancing_since_ns_ = 0;
  std::int64_t fault_start_ns_ = 0;
  bool fault_may_resume_ = false;
  bool resume_pending_ = false;  ///< fresh again within the window, settling
  std::int64_t fresh_since_ns_ = 0;
};

}  // namespace balancer
