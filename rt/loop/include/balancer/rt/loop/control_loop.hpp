#pragma once
// One 1 kHz cycle of balancerd, as its steps: receive, device health, estimate, state machine,
// command, send, publish. Each step is its own class or function (receive.hpp, device_health.hpp,
// measurements.hpp, loop_state_machine.hpp, active_controller.hpp and gap_routine.hpp,
// motor_output.hpp, telemetry_samples.hpp); this class runs them in order with the one time of
// the cycle (cycle_time.hpp). Devices and controllers are built by the caller; the loop owns no
// I/O set-up.

#include <array>
#include <cstdint>

#include "balancer/control/controller.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/estimation/gap_identifier.hpp"
#include "balancer/estimation/state_estimator.hpp"
#include "balancer/rt/loop/active_controller.hpp"
#include "balancer/rt/loop/cycle_time.hpp"
#include "balancer/rt/loop/device_health.hpp"
#include "balancer/rt/loop/event_log.hpp"
#include "balancer/rt/loop/events.hpp"
#include "balancer/rt/loop/gap_routine.hpp"
#include "balancer/rt/loop/heartbeat.hpp"
#include "balancer/rt/loop/loop_devices.hpp"
#include "balancer/rt/loop/loop_state_machine.hpp"
#include "balancer/rt/loop/loop_stats.hpp"
#include "balancer/rt/loop/measurements.hpp"
#include "balancer/rt/loop/motor_output.hpp"
#include "balancer/rt/loop/receive.hpp"
#include "balancer/rt/loop/recorder.hpp"
#include "balancer/rt/loop/robot_config.hpp"
#include "balancer/rt/loop/telemetry.hpp"
#include "balancer/rt/loop/telemetry_samples.hpp"
#include "balancer/rt/realtime/cyclic.hpp"

namespace balancer {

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
  /// every state but balancing). loop_ns: the loop's clock at the start of the cycle
  /// (CLOCK_MONOTONIC; the simulated time in a lockstep run), for durations and telemetry stamps.
  /// Device ages are taken on the bus's clock (CanBus::now_ns, that of its receive stamps).
  void cycle(std::int64_t loop_ns) noexcept;
  /// Realtime, noexcept: zero duty to both motors (the safe-stop path every fault ends in).
  void stop(std::int64_t loop_ns) noexcept;
  void note_overrun(std::int64_t loop_ns, std::int64_t missed) noexcept;
  /// Set-up, before the first cycle: the last run ended abnormally (rt.latch_file was left), so
  /// the loop starts disarmed, whatever telemetry.commands.start_armed says.
  void disarm_after_abnormal_exit(std::int64_t loop_ns) noexcept;
  /// Set-up: each entry point above, and each command applied, also goes to `r` (balancerd
  /// --record; the devices' traffic is recorded by the RecordingBus and RecordingSpi it is given).
  void record_to(Recorder* r) noexcept { recorder_ = r; }

  [[nodiscard]] LoopState state() const noexcept { return sm_.state(); }
  [[nodiscard]] const LoopStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const EstimatedState& estimate() const noexcept { return estimate_; }
  [[nodiscard]] const StateEstimator& estimator() const noexcept { return estimator_; }
  [[nodiscard]] bool fell() const noexcept { return sm_.state() == LoopState::kFallen; }
  [[nodiscard]] ControllerKind active_controller() const noexcept { return active_.kind(); }
  /// The last routine that ran its course (gap NaN: none yet).
  [[nodiscard]] const GapEstimate& gap_estimate() const noexcept { return gap_.result(); }
  [[nodiscard]] bool gap_routine_running() const noexcept { return gap_.running(); }

 private:
  // The steps, in the order a cycle runs them.
  void apply_commands(std::int64_t loop_ns) noexcept;
  void apply(const LoopCommand& cmd, std::int64_t loop_ns) noexcept;
  [[nodiscard]] CycleTime receive(std::int64_t loop_ns) noexcept;
  void check_devices(CycleTime t) noexcept;
  /// Estimate and the state machine: whether to drive this cycle, and from which measurements.
  struct Decision {
    bool drive = false;
    Measurements m;
  };
  [[nodiscard]] Decision decide(CycleTime t) noexcept;
  void follow(const LoopStateMachine::AfterEstimate& step, bool estimator_reset,
              std::int64_t loop_ns) noexcept;
  void command(const Measurements& m, CycleTime t) noexcept;
  void count_balancing(std::int64_t loop_ns) noexcept;
  void send_stop(std::int64_t loop_ns) noexcept;
  void publish(CycleTime t) noexcept;
  void beat() noexcept;

  void note(const LoopTransition& t, std::int64_t loop_ns) noexcept;
  /// A NaN or infinity in the estimate or the command: a fault only an arm clears (the caller
  /// stops).
  void note_non_finite(std::int64_t loop_ns) noexcept;
  [[nodiscard]] HealthDevices health_devices() const noexcept {
    return {d_.imu, d_.left, d_.right};
  }

  const Config& c_;
  LoopDevices d_;
  LoopStats stats_;
  EventLog log_;
  Telemetry* telemetry_;
  const CyclicStats* timing_;
  LoopHeartbeat* heartbeat_;
  Recorder* recorder_ = nullptr;
  BusWatch bus_watch_;
  DeviceHealth health_;
  StateEstimator estimator_;
  EstimatedState estimate_;
  LoopStateMachine sm_;
  ActiveController active_;
  GapRoutine gap_;  ///< while it runs, its dither is added to load-lqr's command
  MotorOutput motors_;
  TelemetrySamples samples_;
  std::int64_t balancing_start_ns_ = 0;
  std::int64_t overruns_unlogged_ = 0;
  std::int64_t last_overrun_log_ns_ = 0;
};

}  // namespace balancer
