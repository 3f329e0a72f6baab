#pragma once
// One 1 kHz cycle of balancerd: read everything received, estimate, control, send both motor
// commands, account. Devices and controller are built by the caller; the loop owns no I/O set-up.

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "balancer/control/controller.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/control/gap_dither.hpp"
#include "balancer/drivers/as5047p.hpp"
#include "balancer/drivers/can_bus.hpp"
#include "balancer/drivers/j1939_imu_driver.hpp"
#include "balancer/drivers/motor_driver.hpp"
#include "balancer/estimation/gap_identifier.hpp"
#include "balancer/estimation/state_estimator.hpp"
#include "balancer/rt/loop/events.hpp"
#include "balancer/rt/loop/heartbeat.hpp"
#include "balancer/rt/loop/loop_state_machine.hpp"
#include "balancer/rt/loop/recorder.hpp"
#include "balancer/rt/loop/robot_config.hpp"
#include "balancer/rt/loop/telemetry.hpp"
#include "balancer/rt/realtime/cyclic.hpp"
#include "balancer/rt/realtime/latency_histogram.hpp"

namespace balancer {

struct LoopDevices {
  CanBus& bus;  ///< SocketCanBus on a robot; SimTimeBus in a lockstep run; InMemoryCanBus in tests
  MotorDriver& left;
  MotorDriver& right;
  J1939Imu& imu;
  As5047pEncoder& encoder;
};

/// Every controller the loop can switch to live, by ControllerKind, and the one that starts.
struct LoopControllers {
  std::array<Controller*, kAllControllers.size()> by_kind{};  ///< none may be null
  ControllerKind active = ControllerKind::kWeighted;
};

/// Set-up: every controller designed from one configuration, and owned; loop() is the loop's
/// view of them (balancerd, balancer-lab replay, the tests and benchmarks build theirs so).
class ControllerSet {
 public:
  ControllerSet(const RobotParams& robot, const ControlConfig& control);
  [[nodiscard]] LoopControllers loop(ControllerKind active) const noexcept;

 private:
  std::array<std::unique_ptr<Controller>, kAllControllers.size()> owned_;
};

/// Set-up: the receive filters of the loop's devices (both motors, the IMU), for its bus.
[[nodiscard]] std::vector<can_filter> device_filters(const MotorDriver& left,
                                                     const MotorDriver& right, const J1939Imu& imu);

struct LoopStats {
  std::uint64_t cycles = 0;
  std::uint64_t balancing_cycles = 0;
  std::uint64_t stale_cycles = 0;    ///< cycles with stop commands for stale data
  std::uint64_t resumes = 0;         ///< short faults after which balancing resumed
  std::uint64_t unknown_frames = 0;  ///< received frames no device claimed
  std::uint64_t send_failures = 0;
  std::uint64_t log_dropped = 0;
  std::uint64_t commands_applied = 0;
  std::uint64_t non_finite = 0;      ///< cycles whose estimate or command was NaN or infinite
  std::uint64_t fault_requests = 0;  ///< fault-code requests sent to the motor drivers
  std::uint32_t fault_causes = 0;    ///< every FaultCause seen in this run (bits)
  double tilt_min_rad = 0.0;         ///< estimated, balancing, after the first second
  double tilt_max_rad = 0.0;
  bool tilt_seen = false;
  LatencyHistogram sensor_to_command;  ///< newest ARI kernel RX time -> commands sent
};

class ControlLoop {
 public:
  /// Set-up; throws std::invalid_argument if a controller is missing. The controllers and the
  /// estimator are used as they are in the lab. With `telemetry` the loop publishes its state and
  /// diagnostics (timing from `timing`, if given) and takes commands; without, it never looks.
  /// With `heartbeat` it shows each cycle there (balancerd's notifier tells systemd).
  ControlLoop(const Config& c, LoopDevices d, LoopControllers controllers, LogRing& log,
              Telemetry* telemetry = nullptr, const CyclicStats* timing = nullptr,
              LoopHeartbeat* heartbeat = nullptr);

  /// Realtime, noexcept, allocation-free; sends exactly one command to each motor (a stop in
  /// every state but balancing). mono_ns: the loop's clock at the start of the cycle
  /// (CLOCK_MONOTONIC; the simulated time in a lockstep run), for durations and telemetry stamps.
  /// Device ages are taken on the bus's clock (CanBus::now_ns, that of its receive stamps).
  void cycle(std::int64_t mono_ns) noexcept;
  /// Realtime, noexcept: zero duty to both motors (the safe-stop path every fault ends in).
  void stop(std::int64_t mono_ns) noexcept;
  void note_overrun(std::int64_t mono_ns, std::int64_t missed) noexcept;
  /// Set-up, before the first cycle: the last run ended abnormally (rt.latch_file was left), so
  /// the loop starts disarmed, whatever telemetry.commands.start_armed says.
  void disarm_after_abnormal_exit(std::int64_t mono_ns) noexcept;
  /// Set-up: each entry point above, and each command applied, also goes to `r` (balancerd
  /// --record; the devices' traffic is recorded by the RecordingBus and RecordingSpi it is given).
  void record_to(Recorder* r) noexcept { recorder_ = r; }

  [[nodiscard]] LoopState state() const noexcept { return sm_.state(); }
  [[nodiscard]] const LoopStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const EstimatedState& estimate() const noexcept { return estimate_; }
  [[nodiscard]] const StateEstimator& estimator() const noexcept { return estimator_; }
  [[nodiscard]] bool fell() const noexcept { return sm_.state() == LoopState::kFallen; }
  [[nodiscard]] ControllerKind active_controller() const noexcept { return active_; }
  /// The last routine that ran its course (gap NaN: none yet).
  [[nodiscard]] const GapEstimate& gap_estimate() const noexcept { return gap_result_; }
  [[nodiscard]] bool gap_routine_running() const noexcept { return gap_routine_; }

 private:
  void control(std::int64_t mono_ns) noexcept;
  void apply_commands(std::int64_t mono_ns) noexcept;
  void apply(const LoopCommand& cmd, std::int64_t mono_ns) noexcept;
  void publish(std::int64_t mono_ns, std::int64_t rx_now_ns) noexcept;
  [[nodiscard]] double battery_V() const noexcept;
  void log(std::int64_t t, LoopEvent e, std::int64_t a = 0, double x = 0.0) noexcept;
  void note(const LoopTransition& t, std::int64_t mono_ns) noexcept;
  /// FaultCause bits of the devices that are stale now.
  std::uint32_t stale_devices(std::int64_t mono_ns, std::int64_t rx_now_ns) noexcept;
  /// FaultCause bits of a driver's own fault or heat (faults only an arm clears).
  std::uint32_t driver_faults(std::int64_t mono_ns) noexcept;
  /// Both drivers are asked for their fault code at fault_poll_hz, from the first cycle on.
  void poll_driver_faults() noexcept;
  void send_stop() noexcept;
  /// A CAN_LINK event when the bus's link state changed since the last look.
  void note_link(std::int64_t mono_ns) noexcept;
  /// unheard:: bits of what has not been heard from once since start: the IMU's two PGNs, each
  /// driver's STATUS, STATUS_4, STATUS_5 and fault-code answer, a valid encoder angle.
  [[nodiscard]] std::uint32_t unheard_devices() const noexcept;
  /// A NaN or infinity in the estimate or the command: a fault only an arm clears, and stops.
  void stop_non_finite(std::int64_t mono_ns) noexcept;
  /// The gap routine's dither for this cycle (0 when none runs); feeds the identifier.
  [[nodiscard]] double gap_routine_step(const Measurements& m, std::int64_t mono_ns) noexcept;
  void abort_gap_routine() noexcept;

  const Config& c_;
  LoopDevices d_;
  std::array<Controller*, kAllControllers.size()> controllers_;
  ControllerKind active_;
  LogRing& log_;
  Telemetry* telemetry_;
  const CyclicStats* timing_;
  LoopHeartbeat* heartbeat_;
  Recorder* recorder_ = nullptr;
  StateEstimator estimator_;
  EstimatedState estimate_;
  // The gap routine: while it runs, its dither is added to load-lqr's command.
  GapDither dither_;
  GapIdentifier gap_;
  GapEstimate gap_result_;  ///< of the last routine that ran its course
  GapRoutineState gap_state_ = GapRoutineState::kNever;
  bool gap_routine_ = false;
  std::uint64_t gap_cycles_ = 0;
  std::int64_t load_lqr_since_ns_ =
      -1;  ///< load-lqr took over (or resumed) then; -1: it does not drive
  LoopStateMachine sm_;
  LoopStats stats_;
  std::int64_t rx_now_ns_ = 0;  ///< the bus's now, read after this cycle's receive
  std::int64_t now_ns_ = 0;     ///< this cycle's mono_ns
  // Freshness limits from the devices section, in the loop's nanoseconds (set-up).
  std::int64_t imu_timeout_ns_ = 0;
  std::int64_t status_timeout_ns_ = 0;
  std::int64_t battery_timeout_ns_ = 0;       ///< 3 STATUS_5 periods
  std::int64_t temp_timeout_ns_ = 0;          ///< 3 STATUS_4 periods
  std::int64_t fault_answer_timeout_ns_ = 0;  ///< 3 fault-poll periods
  std::uint64_t poll_period_cycles_ = 100;
  std::array<std::uint8_t, 2> fault_logged_{};  ///< the driver fault code last logged
  std::int64_t balancing_start_ns_ = 0;
  // Where the active controller holds the robot: the wheel angle when it took over (balancing
  // began, or a command selected it), so that a switch is bumpless and does not drive the robot
  // back to where an earlier controller started. A resume after a short fault keeps it.
  double wheel_origin_rad_ = 0.0;
  double load_wheel_origin_rad_ = 0.0;  ///< the same place, as the load-side estimate saw it
  bool hold_here_ = false;
  bool drove_last_cycle_ = false;  ///< a drive went out last cycle (the estimator's `driving`)
  int encoder_failures_ = 0;
  double motor_angle_rad_ = 0.0;
  bool have_angle_ = false;
  CanErrorState::Level can_level_ = CanErrorState::Level::kActive;
  bool link_up_ = true;
  bool stale_logged_ = false;
  std::int64_t overruns_unlogged_ = 0;
  std::int64_t last_overrun_log_ns_ = 0;
  // What the motors were last told, for the state sample.
  ControlOutput out_;
  std::array<double, 2> duty_{};  ///< left, right, before the mounting signs
  // Telemetry bookkeeping.
  std::uint64_t state_sequence_ = 0;
  std::uint64_t diagnostics_sequence_ = 0;
  std::int64_t first_cycle_ns_ = 0;
  std::int64_t last_diagnostics_ns_ = 0;
  std::uint64_t last_bus_bits_ = 0;
};

}  // namespace balancer
