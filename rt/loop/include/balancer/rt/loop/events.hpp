#pragma once
// What the RT thread tells the log: fixed-size records through an SPSC ring, formatted and
// written by spdlog on a non-RT thread, and published as rt/balancer/events when telemetry is on.
// The event numbers are the Event_ kinds (Event.msg's constants, dds_idl/src/dds_topics.cpp):
// append, never renumber.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>

#include "balancer/rt/realtime/spsc_ring.hpp"

namespace spdlog {
class logger;
}

namespace balancer {

enum class LoopEvent : std::uint8_t {
  kSensorsFresh,   ///< every device fresh: warm-up starts
  kBalancing,      ///< warm-up done: the controller drives the motors
  kResumed,        ///< fresh again after a short fault: balancing resumes; a = fault length in us
  kImuStale,       ///< a = age in us
  kEncoderStale,   ///< a = consecutive failed reads
  kMotorStale,     ///< a = 0 left / 1 right, x = age in s
  kFell,           ///< x = tilt (rad)
  kOverrun,        ///< a = cycles missed since the last such record (at most one a second)
  kCanErrorLevel,  ///< a = CanErrorState::Level
  kStopSent,       ///< a = stop frames sent
  kStarted,        ///< balancerd is up (publisher thread; a = state decimation)
  kStopping,       ///< balancerd is shutting down (publisher thread)
  kArmed,          ///< arm command applied; a = 0 if it was armed already
  kDisarmed,       ///< disarm command: zero duty until armed
  kEmergencyStop,  ///< e-stop command: zero duty, latched until armed
  kControllerSelected,  ///< a = ControllerKind now driving the motors
  kCommandRejected,     ///< publisher thread: a = the command's sequence number; text says why
  kCommandQueueFull,    ///< publisher thread: a valid command the RT thread could not take yet
  kFault,               ///< a = FaultCause bits; x = 1 if it may still resume, 0 if it needs an arm
  kFaultLatched,        ///< the fault now needs an arm: a = its length so far in us, x = tilt (rad)
  kWaitingUpright,      ///< warm-up done, tilt x (rad) beyond rt.start_tilt_rad: not balancing yet
  kStartedDisarmed,     ///< the last run ended abnormally (rt.latch_file): disarmed until armed
  kDriverFault,         ///< a motor driver's own fault: a = 0 left / 1 right, x = its fault code
  kCanLink,             ///< a = 0: the CAN interface went down or away; 1: its socket reopened
  kArmExpired,  ///< armed a ms ago and never balanced (x = the stale devices' FaultCause bits)
  kGapRoutine,  ///< a = GapRoutineStep; x = the gap estimate (rad, motor side) when done, NaN: none
};

/// kGapRoutine's steps.
enum class GapRoutineStep : std::int64_t {
  kStarted = 0,
  kDone = 1,
  kAborted = 2,  ///< the robot stopped balancing, or another controller was selected
  kRefused = 3,  ///< not balancing with load-lqr for at least 1 s
  kBusy = 4,     ///< a routine is running already
};

/// What Diagnostics' gap_routine says (Diagnostics.msg GAP_ROUTINE_*).
enum class GapRoutineState : std::uint8_t { kNever = 0, kRunning = 1, kDone = 2, kAborted = 3 };

struct LogRecord {
  std::int64_t time_ns;  ///< the loop's clock (CLOCK_MONOTONIC; simulated in a lockstep run)
  LoopEvent event;
  std::int64_t a;
  double x;
};

/// Human-readable text of a record (the log line and the Event_ text) and whether it is a
/// warning or worse. Not realtime (formats a string).
struct EventText {
  std::string text;
  bool warning = false;
};
[[nodiscard]] EventText describe(const LogRecord& r);

using LogRing = SpscRing<LogRecord, 1024>;

/// Drains the ring every 10 ms into an spdlog logger and, if given, an event sink (the DDS
/// publisher). Start after set-up, stop before exit.
class LogThread {
 public:
  using Sink = std::function<void(const LogRecord&, const EventText&)>;
  LogThread(LogRing& ring, spdlog::logger& logger, Sink sink = {});
  ~LogThread();
  LogThread(const LogThread&) = delete;
  LogThread& operator=(const LogThread&) = delete;
  void drain() noexcept;  ///< also called once more at stop

 private:
  LogRing& ring_;
  spdlog::logger& logger_;
  Sink sink_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

}  // namespace balancer
