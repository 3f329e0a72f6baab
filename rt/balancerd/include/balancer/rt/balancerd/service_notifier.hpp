#pragma once
// balancerd under systemd (Type=notify, WatchdogSec=): READY=1 once every device has been heard
// from and the loop runs, STATUS= with the loop's state, and WATCHDOG=1 only while the RT loop
// makes progress (at least half the cycles it should have run since the last look), so that a
// stalled or starved loop stops the keep-alive and systemd restarts the service (which comes up
// disarmed: rt.latch_file). Told over $NOTIFY_SOCKET with libsystemd's sd_notify, from a thread of
// its own (SCHED_OTHER, off the loop's CPU where there is another), so that the RT thread never
// makes the call and a stall can still be reported. Outside systemd ($NOTIFY_SOCKET unset) nothing
// runs.

#include <spdlog/logger.h>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "balancer/rt/loop/heartbeat.hpp"
#include "balancer/rt/loop/loop_state_machine.hpp"

namespace balancer {

/// What to tell the service manager after each look at the loop (pure; the notifier's rules).
class ServiceNotices {
 public:
  /// progress_cycles: the cycles since the last look that count as a loop that runs.
  explicit ServiceNotices(std::uint64_t progress_cycles = 1) : progress_cycles_(progress_cycles) {}
  /// The notification for this look ("" for none), sd_notify's newline-separated assignments:
  /// WATCHDOG=1 if the loop made progress since the last look; READY=1 once, the first time it
  /// does with every device heard from (unheard: LoopHeartbeat's bits, 0); STATUS= when what it
  /// shows has changed (before READY, what it still waits to hear from).
  std::string look(std::uint64_t cycles, LoopState state, std::uint32_t unheard);

 private:
  std::uint64_t progress_cycles_;
  std::uint64_t last_cycles_ = 0;
  bool ran_ = false;
  bool ready_ = false;
  std::string status_;
};

/// The devices named by unheard:: bits, e.g. "IMU ACCS, left VESC STATUS_4" ("" for none).
std::string unheard_names(std::uint32_t bits);

class ServiceNotifier {
 public:
  /// Set-up: starts the notifier thread if systemd asked for notifications ($NOTIFY_SOCKET). It
  /// looks at the heartbeat every half watchdog period ($WATCHDOG_USEC), at most every 100 ms.
  /// control_period_ns: the loop's period on the wall clock (0: simulated time, where any cycle
  /// is progress); progress: the share of a look's cycles that counts as progress
  /// (rt.watchdog_progress). The thread runs on the CPUs of the thread that creates it
  /// (balancerd's main thread: off the loop's).
  ServiceNotifier(const LoopHeartbeat& heartbeat, spdlog::logger& log,
                  std::int64_t control_period_ns, double progress);
  ~ServiceNotifier();  ///< STOPPING=1, and the thread ends
  ServiceNotifier(const ServiceNotifier&) = delete;
  ServiceNotifier& operator=(const ServiceNotifier&) = delete;
  /// Whether systemd listens (the thread runs).
  [[nodiscard]] bool active() const noexcept { return thread_.joinable(); }
  /// The watchdog period systemd asked for, in microseconds (0: none).
  [[nodiscard]] std::uint64_t watchdog_usec() const noexcept { return watchdog_usec_; }
  [[nodiscard]] std::chrono::microseconds look_every() const noexcept { return every_; }
  /// The cycles between two looks that count as progress.
  [[nodiscard]] std::uint64_t progress_cycles() const noexcept { return progress_cycles_; }

 private:
  void run();

  const LoopHeartbeat& heartbeat_;
  spdlog::logger& log_;
  std::uint64_t watchdog_usec_ = 0;
  std::chrono::microseconds every_{100000};
  std::uint64_t progress_cycles_ = 1;
  std::uint64_t failures_ = 0;  ///< sd_notify calls that failed (the first is logged)
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::thread thread_;
};

/// balancerd's logger: to the journal (SYSLOG_IDENTIFIER=name, spdlog's levels as syslog
/// priorities) when systemd connected stderr to it ($JOURNAL_STREAM names stderr), else to
/// stderr.
std::shared_ptr<spdlog::logger> make_daemon_logger(const std::string& name);
/// Whether $JOURNAL_STREAM ("DEVICE:INODE") names the file that stderr is.
[[nodiscard]] bool stderr_is_the_journal() noexcept;

}  // namespace balancer
