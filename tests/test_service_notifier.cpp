// balancerd under systemd: what it tells the service manager (READY, STATUS, the loop's
// watchdog), first as pure rules, then over a real $NOTIFY_SOCKET that this test binds in
// systemd's place and reads datagram by datagram (libsystemd's sd_notify does the sending).
#include <gtest/gtest.h>
#include <poll.h>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <thread>

#include "balancer/rt/service_notifier.hpp"

namespace balancer {
namespace {

TEST(ServiceNotices, ReadyOnceEveryDeviceIsHeardWatchdogOnlyWhileTheLoopRuns) {
  ServiceNotices n;
  EXPECT_EQ(n.look(0, LoopState::kWaiting, false), "STATUS=starting: the loop has not run yet\n");
  EXPECT_EQ(n.look(5, LoopState::kWaiting, false),
            "WATCHDOG=1\nSTATUS=starting: not every device heard from yet (IMU, both motor "
            "drivers, encoder)\n");
  EXPECT_EQ(n.look(9, LoopState::kWaiting, false), "WATCHDOG=1\n") << "nothing else changed";
  EXPECT_EQ(n.look(10, LoopState::kDisarmed, true), "WATCHDOG=1\nREADY=1\nSTATUS=loop disarmed\n")
      << "ready also when it starts disarmed (after an abnormal exit)";
  EXPECT_EQ(n.look(20, LoopState::kBalancing, true), "WATCHDOG=1\nSTATUS=loop balancing\n")
      << "ready once";
  EXPECT_EQ(n.look(20, LoopState::kBalancing, true),
            "STATUS=loop stalled: no cycle since the last look\n")
      << "no keep-alive without a cycle";
  EXPECT_EQ(n.look(20, LoopState::kBalancing, true), "");
  EXPECT_EQ(n.look(21, LoopState::kBalancing, true), "WATCHDOG=1\nSTATUS=loop balancing\n");
}

// systemd's end of $NOTIFY_SOCKET: a datagram socket bound at a path.
class NotifySocket {
 public:
  NotifySocket() : path_(::testing::TempDir() + "notify-" + std::to_string(getpid())) {
    ::unlink(path_.c_str());
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path_.c_str(), sizeof a.sun_path - 1);
    ok_ = fd_ >= 0 && bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~NotifySocket() {
    if (fd_ >= 0) close(fd_);
    ::unlink(path_.c_str());
  }
  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  /// The next datagram within `ms`, or "" if none came.
  std::string next(int ms) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, ms) != 1) return "";
    char buf[4096];
    const ssize_t n = recv(fd_, buf, sizeof buf, 0);
    return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
  }
  /// Datagrams until one contains `what` (true), or none came for 30 s (false).
  bool until(const std::string& what, int* watchdogs = nullptr) {
    for (std::string d; !(d = next(30000)).empty();) {
      if (watchdogs != nullptr && d.find("WATCHDOG=1") != std::string::npos) ++*watchdogs;
      if (d.find(what) != std::string::npos) return true;
    }
    return false;
  }

 private:
  std::string path_;
  int fd_ = -1;
  bool ok_ = false;
};

TEST(ServiceNotifier, TellsSystemdOverItsSocketAndStopsTheKeepAliveWhenTheLoopStalls) {
  NotifySocket systemd;
  ASSERT_TRUE(systemd.ok());
  ::setenv("NOTIFY_SOCKET", systemd.path().c_str(), 1);
  ::setenv("WATCHDOG_USEC", "20000", 1);
  ::setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
  auto log = spdlog::null_logger_mt("notifier-test");
  LoopHeartbeat heartbeat;
  heartbeat.state = static_cast<std::uint8_t>(LoopState::kBalancing);
  heartbeat.devices_heard = true;
  std::atomic<bool> running{true};
  std::thread loop([&] {  // a loop that runs: a cycle a millisecond
    while (running) {
      heartbeat.cycles.fetch_add(1);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  std::optional<ServiceNotifier> notifier(std::in_place, heartbeat, *log);
  EXPECT_TRUE(notifier->active());
  EXPECT_EQ(notifier->watchdog_usec(), 20000u);
  int watchdogs = 0;
  EXPECT_TRUE(systemd.until("READY=1", &watchdogs));
  EXPECT_TRUE(systemd.until("STATUS=loop balancing", &watchdogs));
  running = false;  // the loop stalls
  loop.join();
  EXPECT_TRUE(systemd.until("STATUS=loop stalled"));
  // From the look that saw the stall on, no keep-alive: the cycle count does not move.
  for (std::string d; !(d = systemd.next(200)).empty();)
    EXPECT_EQ(d.find("WATCHDOG=1"), std::string::npos) << d;
  notifier.reset();
  EXPECT_TRUE(systemd.until("STOPPING=1"));
  EXPECT_GE(watchdogs, 1);
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  ::unsetenv("WATCHDOG_PID");
  spdlog::drop("notifier-test");
}

TEST(ServiceNotifier, OutsideSystemdNothingRuns) {
  ::unsetenv("NOTIFY_SOCKET");
  auto log = spdlog::null_logger_mt("notifier-off-test");
  LoopHeartbeat heartbeat;
  const ServiceNotifier notifier(heartbeat, *log);
  EXPECT_FALSE(notifier.active());
  spdlog::drop("notifier-off-test");
}

TEST(DaemonLogger, TheJournalOnlyWhenJournalStreamNamesStderr) {
  struct stat st {};
  ASSERT_EQ(fstat(2, &st), 0);
  const std::string mine = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  ::setenv("JOURNAL_STREAM", mine.c_str(), 1);
  EXPECT_TRUE(stderr_is_the_journal());
  ::setenv("JOURNAL_STREAM",
           (std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino + 1)).c_str(), 1);
  EXPECT_FALSE(stderr_is_the_journal()) << "a child whose stderr was redirected elsewhere";
  ::setenv("JOURNAL_STREAM", "not a stream", 1);
  EXPECT_FALSE(stderr_is_the_journal());
  ::unsetenv("JOURNAL_STREAM");
  EXPECT_FALSE(stderr_is_the_journal());
}

}  // namespace
}  // namespace balancer
