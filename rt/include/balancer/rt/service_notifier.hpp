#pragma once
// balancerd under systemd (Type=notify, WatchdogSec=): READY=1 once every device has been heard
// from and the loop runs, STATUS= with the loop's state, and WATCHDOG=1 only while the RT loop
// makes progress, so that a stalled loop stops the keep-alive and systemd restarts the service
// (which comes up disarmed: rt.latch_file). Told over $NOTIFY_SOCKET with libsystemd's sd_notify,
// from a thread of its own that is not real-time and not on the loop's CPU. Outside systemd
// ($NOTIFY_SOCKET unset) nothing runs.

#include <spdlog/logger.h>

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "balancer/rt/heartbeat.hpp"
#include "balancer/rt/loop_state_machine.hpp"

namespace balancer {

/// What to tell the service manager after each look at the loop (pure; the notifier's rules).
class ServiceNotices {
 public:
  /// The notification for this look ("" for none), sd_notify's newline-separated assignments:
  /// WATCHDOG=1 if the loop ran a cycle since the last look; READY=1 once, the first time it runs
  /// with every device heard from; STATUS= when what it shows has changed.
  std::string look(std::uint64_t cycles, LoopState state, bool devices_heard);

 private:
  std::uint64_t last_cycles_ = 0;
  bool ran_ = false;
  bool ready_ = false;
  std::string status_;
};

class ServiceNotifier {
 public:
  /// Set-up: starts the notifier thread if systemd asked for notifications ($NOTIFY_SOCKET). It
  /// looks at the heartbeat every half watchdog period ($WATCHDOG_USEC), else every 500 ms.
  ServiceNotifier(const LoopHeartbeat& heartbeat, spdlog::logger& log);
  ~ServiceNotifier();  ///< STOPPING=1, and the thread ends
  ServiceNotifier(const ServiceNotifier&) = delete;
  ServiceNotifier& operator=(const ServiceNotifier&) = delete;
  /// Whether systemd listens (the thread runs).
  [[nodiscard]] bool active() const noexcept { return thread_.joinable(); }
  /// The watchdog period systemd asked for, in microseconds (0: none).
  [[nodiscard]] std::uint64_t watchdog_usec() const noexcept { return watchdog_usec_; }

 private:
  void run();

  const LoopHeartbeat& heartbeat_;
  spdlog::logger& log_;
  std::uint64_t watchdog_usec_ = 0;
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
