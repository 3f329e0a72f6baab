#include "balancer/rt/balancerd/service_notifier.hpp"

#include <pthread.h>
#include <sched.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <sys/stat.h>
#include <systemd/sd-daemon.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <utility>

namespace balancer {

std::string unheard_names(std::uint32_t bits) {
  using namespace unheard;
  static constexpr std::pair<std::uint32_t, const char*> kNames[] = {
      {kImuRate, "IMU ARI"},
      {kImuAccel, "IMU ACCS"},
      {kEncoder, "encoder angle"},
      {kLeftStatus, "left VESC STATUS"},
      {kLeftTemp, "left VESC STATUS_4"},
      {kLeftInput, "left VESC STATUS_5"},
      {kLeftFault, "left VESC fault code"},
      {kRightStatus, "right VESC STATUS"},
      {kRightTemp, "right VESC STATUS_4"},
      {kRightInput, "right VESC STATUS_5"},
      {kRightFault, "right VESC fault code"}};
  std::string names;
  for (const auto& [bit, name] : kNames) {
    if ((bits & bit) != 0) names += (names.empty() ? "" : ", ") + std::string(name);
  }
  return names;
}

std::string ServiceNotices::look(std::uint64_t cycles, LoopState state, std::uint32_t unheard) {
  const bool progress = cycles >= last_cycles_ + progress_cycles_;
  last_cycles_ = cycles;
  ran_ = ran_ || progress;
  std::string out;
  if (progress) out += "WATCHDOG=1\n";
  if (progress && unheard == 0 && !ready_) {
    ready_ = true;
    out += "READY=1\n";
  }
  std::string status;
  if (!ran_) {
    status = "starting: the loop has not run yet";
  } else if (!progress) {
    status = "loop stalled: fewer than " + std::to_string(progress_cycles_) +
             " cycle(s) since the last look";
  } else if (!ready_) {
    status = "starting: waiting to hear from " + unheard_names(unheard);
  } else {
    status = std::string("loop ") + to_string(state);
  }
  if (status != status_) {
    status_ = status;
    out += "STATUS=" + status + "\n";
  }
  return out;
}

ServiceNotifier::ServiceNotifier(const LoopHeartbeat& heartbeat, spdlog::logger& log,
                                 std::int64_t control_period_ns, double progress)
    : heartbeat_(heartbeat), log_(log) {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  if (socket == nullptr || *socket == '\0') return;
  std::uint64_t usec = 0;
  const int r = sd_watchdog_enabled(0, &usec);
  if (r < 0) log_.warn("systemd: WATCHDOG_USEC or WATCHDOG_PID unreadable (error {})", -r);
  watchdog_usec_ = r > 0 ? usec : 0;
  const std::uint64_t half = watchdog_usec_ > 0 ? watchdog_usec_ / 2 : 100000;
  every_ = std::chrono::microseconds(std::clamp<std::uint64_t>(half, 1000, 100000));
  if (control_period_ns > 0) {
    const double cycles_per_look =
        static_cast<double>(every_.count()) * 1000.0 / static_cast<double>(control_period_ns);
    progress_cycles_ =
        std::max<std::uint64_t>(1, static_cast<std::uint64_t>(cycles_per_look * progress));
  }
  if (watchdog_usec_ > 0) {
    log_.info(
        "systemd: WATCHDOG=1 every {} ms while the loop runs at least {} cycles in it "
        "(WatchdogSec {} ms)",
        every_.count() / 1000.0, progress_cycles_, watchdog_usec_ / 1000.0);
    if (watchdog_usec_ < 20000)
      log_.warn("systemd: WatchdogSec is {} ms, a few control periods only",
                watchdog_usec_ / 1000.0);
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
  (void)sd_notify(0, "STOPPING=1\nSTATUS=stopping");
  if (failures_ > 1) log_.warn("systemd: {} sd_notify calls failed in all", failures_);
}

void ServiceNotifier::run() {
  // Whatever the process was started with (a unit's CPUSchedulingPolicy=): an ordinary thread.
  pthread_setname_np(pthread_self(), "balancerd-sd");
  const sched_param ordinary{};
  (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &ordinary);
  ServiceNotices notices(progress_cycles_);
  std::unique_lock<std::mutex> lock(mutex_);
  while (!wake_.wait_for(lock, every_, [this] { return stop_; })) {
    const std::string n =
        notices.look(heartbeat_.cycles.load(std::memory_order_relaxed),
                     static_cast<LoopState>(heartbeat_.state.load(std::memory_order_relaxed)),
                     heartbeat_.unheard.load(std::memory_order_relaxed));
    if (n.empty() || sd_notify(0, n.c_str()) >= 0) continue;
    if (failures_++ == 0) log_.warn("systemd: sd_notify failed (later failures are counted)");
  }
}

bool stderr_is_the_journal() noexcept {
  const char* stream = std::getenv("JOURNAL_STREAM");
  if (stream == nullptr || *stream < '0' || *stream > '9') return false;
  char* colon = nullptr;
  errno = 0;
  const unsigned long long dev = std::strtoull(stream, &colon, 10);
  if (errno != 0 || *colon != ':' || colon[1] < '0' || colon[1] > '9') return false;
  char* end = nullptr;
  const unsigned long long ino = std::strtoull(colon + 1, &end, 10);
  if (errno != 0 || *end != '\0') return false;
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
