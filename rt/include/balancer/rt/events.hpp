#pragma once
// What the RT thread tells the log: fixed-size records through an SPSC ring, formatted and
// written by spdlog on a non-RT thread.

#include <atomic>
#include <cstdint>
#include <thread>

#include "balancer/rt/spsc_ring.hpp"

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
};

struct LogRecord {
  std::int64_t time_ns;  ///< CLOCK_MONOTONIC
  LoopEvent event;
  std::int64_t a;
  double x;
};

using LogRing = SpscRing<LogRecord, 1024>;

/// Drains the ring every 10 ms into an spdlog logger. Start after set-up, stop before exit.
class LogThread {
 public:
  LogThread(LogRing& ring, spdlog::logger& logger);
  ~LogThread();
  LogThread(const LogThread&) = delete;
  LogThread& operator=(const LogThread&) = delete;
  void drain() noexcept;  ///< also called once more at stop

 private:
  LogRing& ring_;
  spdlog::logger& logger_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

}  // namespace balancer
