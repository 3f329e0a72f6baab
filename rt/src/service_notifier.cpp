#include "balancer/rt/service_notifier.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <sys/stat.h>
#include <systemd/sd-daemon.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>

namespace balancer {

std::string ServiceNotices::look(std::uint64_t cycles, LoopState state, bool devices_heard) {
  const bool progress = cycles > last_cycles_;
  last_cycles_ = cycles;
  ran_ = ran_ || progress;
  std::string out;
  if (progress) out += "WATCHDOG=1\n";
  if (progress && devices_heard && !ready_) {
    ready_ = true;
    out += "READY=1\n";
  }
  std::string status;
  if (!ran_) {
    status = "starting: the loop has not run yet";
  } else if (!progress) {
    status = "loop stalled: no cycle since the last look";
  } else if (!ready_) {
    status = "starting: not every device heard from yet (IMU, both motor drivers, encoder)";
  } else {
    status = std::string("loop ") + to_string(state);
  }
  if (status != status_) {
    status_ = status;
    out += "STATUS=" + status + "\n";
  }
  return out;
}

ServiceNotifier::ServiceNotifier(const LoopHeartbeat& heartbeat, spdlog::logger& log)
    : heartbeat_(heartbeat), log_(log) {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  if (socket == nullptr || *socket == '\0') return;
  std::uint64_t usec = 0;
  const int r = sd_watchdog_enabled(0, &usec);
  if (r < 0) log_.warn("systemd: WATCHDOG_USEC or WATCHDOG_PID unreadable (error {})", -r);
  watchdog_usec_ = r > 0 ? usec : 0;
  if (watchdog_usec_ > 0) {
    log_.info("systemd: WATCHDOG=1 every {} ms while the loop runs (WatchdogSec {} ms)",
              watchdog_usec_ / 2000, watchdog_usec_ / 1000);
  } else {
    log_.info("systemd: notifications on, no watchdog (WatchdogSec= unset)");
  }
  thread_ = std::thread([this] { run(); });
}

ServiceNotifier::~ServiceNotifier() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
  (void)sd_notify(0, "STOPPING=1\nSTATUS=stopping: zero duty");
}

void ServiceNotifier::run() {
  const auto every = std::chrono::microseconds(watchdog_usec_ > 0 ? watchdog_usec_ / 2 : 500000);
  ServiceNotices notices;
  std::unique_lock<std::mutex> lock(mutex_);
  while (!wake_.wait_for(lock, every, [this] { return stop_; })) {
    const std::string n =
        notices.look(heartbeat_.cycles.load(std::memory_order_relaxed),
                     static_cast<LoopState>(heartbeat_.state.load(std::memory_order_relaxed)),
                     heartbeat_.devices_heard.load(std::memory_order_relaxed));
    if (!n.empty() && sd_notify(0, n.c_str()) < 0) log_.warn("systemd: sd_notify failed");
  }
}

bool stderr_is_the_journal() noexcept {
  const char* stream = std::getenv("JOURNAL_STREAM");
  if (stream == nullptr) return false;
  unsigned long long dev = 0, ino = 0;
  if (std::sscanf(stream, "%llu:%llu", &dev, &ino) != 2) return false;
  struct stat st {};
  if (fstat(2, &st) != 0) return false;
  return static_cast<unsigned long long>(st.st_dev) == dev &&
         static_cast<unsigned long long>(st.st_ino) == ino;
}

std::shared_ptr<spdlog::logger> make_daemon_logger(const std::string& name) {
  if (stderr_is_the_journal()) return spdlog::systemd_logger_mt(name, name);
  return spdlog::stderr_color_mt(name);
}

}  // namespace balancer
