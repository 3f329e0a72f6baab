#pragma once
// The rt and telemetry sections of a robot's file: balancerd's real-time set-up, its states'
// thresholds, and its DDS telemetry and commands.

#include <cstddef>
#include <string>

namespace balancer {

struct RtConfig {
  std::string scheduling = "fifo";  ///< fifo (the robot) | other (a development machine, no RT)
  int priority = 80;
  int cpu = -1;  ///< -1: no affinity
  bool lock_memory = true;
  std::size_t stack_prefault_bytes = 512 * 1024;
  /// Held on /dev/cpu_dma_latency while the loop runs (0: the CPUs stay in their shallowest idle
  /// state, as cyclictest holds them); -1: not held.
  int cpu_dma_latency_us = 0;
  std::string controller = "weighted";  ///< lqr | pid | switching | weighted | load-lqr
  double fall_tilt_rad = 0.8;
  double estimator_warmup_s = 1.0;  ///< all devices fresh, motors at zero duty, before balancing
  double fault_resume_s = 0.1;      ///< a shorter fault while balancing resumes it, no warm-up
  double start_tilt_rad = 0.15;     ///< balancing starts only this close to upright
  double resume_tilt_rad = 0.2;     ///< a short fault resumes only this close to upright
  double resume_settle_s = 0.01;    ///< ... and after every device has been fresh this long
  double resume_min_balancing_s = 1.0;  ///< ... and only after balancing had lasted this long
  /// An arm (or the start, armed) that has not led to balancing this long is withdrawn: the loop
  /// disarms. 0: it never is.
  double arm_timeout_s = 30.0;
  /// Left by a run that did not end cleanly (crash, signal, watchdog): the next start is disarmed.
  std::string latch_file = "/run/balancer/abnormal-exit";
  /// balancerd --record's file ("": none): every frame in can-utils' log format, and beside it
  /// a companion for balancer-lab replay (rt/recording_file.hpp).
  std::string record;
  /// Under systemd's WatchdogSec=: the share of its cycles the loop must have run since the last
  /// look for the keep-alive (WATCHDOG=1); fewer is a stalled or starved loop.
  double watchdog_progress = 0.5;
  /// wall: CLOCK_MONOTONIC deadlines (a robot). simulation: one cycle per SYNC of balancer-sim
  /// --lockstep, on its simulated time; balancerd also needs --sim-time for it.
  std::string clock = "wall";
};

/// DDS telemetry and commands (rt/balancer/...).
struct TelemetryConfig {
  bool enabled = true;
  int domain_id = 0;
  std::string
      cyclone_config;  ///< Cyclone XML (relative to the file that set it); "": CYCLONEDDS_URI
  /// DDS Security for every topic: balancerd's identity is the enclave folder (SROS2 layout, made
  /// by scripts/make-keystore; relative to the file that set it). Off: anyone on the network may
  /// read the telemetry and, with commands enabled, arm the robot (balancerd warns).
  bool dds_security = false;
  std::string enclave;
  int state_decimation = 1;  ///< publish the state every Nth cycle
  double diagnostics_rate_hz = 10.0;
  /// The publisher thread: 0 SCHED_OTHER; 1..rt.priority-1 SCHED_FIFO, so that other programs on
  /// the robot cannot starve telemetry and commands (the loop still preempts it).
  int publisher_priority = 0;
  bool commands_enabled = false;  ///< accept rt/balancer/command at all
  bool start_armed = true;        ///< false: wait for an arm command before balancing
};

}  // namespace balancer
