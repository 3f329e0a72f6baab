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
#include <vector>

#include "balancer/rt/balancerd/service_notifier.hpp"
#include "support/environment_variable.hpp"

namespace balancer {
namespace {

TEST(ServiceNotices, ReadyOnceEveryDeviceIsHeardWatchdogOnlyWhileTheLoopRuns) {
  ServiceNotices n;
  const std::uint32_t all = unheard::kEveryDevice;
  EXPECT_EQ(n.look(0, LoopState::kWaiting, all), "STATUS=starting: the loop has not run yet\n");
  EXPECT_EQ(n.look(5, LoopState::kWaiting, unheard::kImuAccel | unheard::kRightTemp),
            "WATCHDOG=1\nSTATUS=starting: waiting to hear from IMU ACCS, right VESC STATUS_4\n");
  EXPECT_EQ(n.look(9, LoopState::kWaiting, unheard::kImuAccel | unheard::kRightTemp),
            "WATCHDOG=1\n")
      << "nothing else changed";
  EXPECT_EQ(n.look(10, LoopState::kWaiting, unheard::kRightTemp),
            "WATCHDOG=1\nSTATUS=starting: waiting to hear from right VESC STATUS_4\n");
  EXPECT_EQ(n.look(11, LoopState::kDisarmed, 0), "WATCHDOG=1\nREADY=1\nSTATUS=loop disarmed\n")
      << "ready also when it starts disarmed (after an abnormal exit)";
  EXPECT_EQ(n.look(20, LoopState::kBalancing, 0), "WATCHDOG=1\nSTATUS=loop balancing\n")
      << "ready once";
  EXPECT_EQ(n.look(20, LoopState::kBalancing, 0),
            "STATUS=loop stalled: fewer than 1 cycle(s) since the last look\n")
      << "no keep-alive without a cycle";
  EXPECT_EQ(n.look(20, LoopState::kBalancing, 0), "");
  EXPECT_EQ(n.look(21, LoopState::kBalancing, 0), "WATCHDOG=1\nSTATUS=loop balancing\n");
}

// Every bit has its own name, in the order of the bits, and no name is left for none.
TEST(ServiceNotices, EveryUnheardDeviceIsNamed) {
  EXPECT_EQ(unheard_names(0), "");
  EXPECT_EQ(unheard_names(unheard::kEveryDevice),
            "IMU ARI, IMU ACCS, encoder angle, left VESC STATUS, left VESC STATUS_4, "
            "left VESC STATUS_5, left VESC fault code, right VESC STATUS, right VESC STATUS_4, "
            "right VESC STATUS_5, right VESC fault code");
  for (std::uint32_t bit = 1; bit <= unheard::kEveryDevice; bit <<= 1) {
    const std::string name = unheard_names(bit);
    EXPECT_FALSE(name.empty()) << bit;
    EXPECT_EQ(name.find(','), std::string::npos) << name;
  }
}

// A loop that runs, but far too slowly (starved by a busier thread on its CPU), is no progress.
TEST(ServiceNotices, ALoopThatRunsTooFewCyclesIsStalled) {
  ServiceNotices n(50);  // half of a 100 ms look at 1 kHz
  EXPECT_EQ(n.look(100, LoopState::kBalancing, 0), "WATCHDOG=1\nREADY=1\nSTATUS=loop balancing\n");
  EXPECT_EQ(n.look(149, LoopState::kBalancing, 0),
            "STATUS=loop stalled: fewer than 50 cycle(s) since the last look\n");
  EXPECT_EQ(n.look(199, LoopState::kBalancing, 0), "WATCHDOG=1\nSTATUS=loop balancing\n");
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
    ok_ = path_.size() < sizeof a.sun_path && fd_ >= 0 &&
          bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~NotifySocket() {
    if (fd_ >= 0) close(fd_);
    ::unlink(path_.c_str());
  }
  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  /// The next datagram within `ms`, or "" if none came. Each is kept in heard().
  std::string next(int ms) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, ms) != 1) return "";
    char buf[4096];
    const ssize_t n = recv(fd_, buf, sizeof buf, 0);
    const std::string d = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
    heard_.push_back(d);
    return d;
  }
  /// Datagrams until one from the `from`th heard on contains `what`: its index, or -1 if none
  /// did within 30 s in all (however many others came meanwhile).
  long until(const std::string& what, std::size_t from = 0) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    for (std::size_t i = from;; ++i) {
      while (i >= heard_.size()) {
        if (std::chrono::steady_clock::now() > end) return -1;
        (void)next(100);
      }
      if (heard_[i].find(what) != std::string::npos) return static_cast<long>(i);
    }
  }
  [[nodiscard]] const std::vector<std::string>& heard() const { return heard_; }

 private:
  std::string path_;
  int fd_ = -1;
  bool ok_ = false;
  std::vector<std::string> heard_;
};

// systemd as this process's service manager: its socket, and a watchdog of 20 ms for this pid,
// in the environment until the end of the scope.
struct UnderSystemd {
  UnderSystemd() {
    socket.set(systemd.path());
    usec.set("20000");
    pid.set(std::to_string(getpid()));
  }
  NotifySocket systemd;
  const test::EnvironmentVariable socket{"NOTIFY_SOCKET"}, usec{"WATCHDOG_USEC"},
      pid{"WATCHDOG_PID"};
};

// The loop's cycles are moved by hand, so that what the notifier sees does not depend on how fast
// this machine runs: one jump of 1000 cycles is progress for the next look, whenever it comes,
// and no jump is a stall.
TEST(ServiceNotifier, TellsSystemdOverItsSocketAndStopsTheKeepAliveWhenTheLoopStalls) {
  UnderSystemd under;
  NotifySocket& systemd = under.systemd;
  ASSERT_TRUE(systemd.ok());
  const auto log = std::make_shared<spdlog::logger>(
      "notifier-test", std::make_shared<spdlog::sinks::null_sink_mt>());
  LoopHeartbeat heartbeat;
  heartbeat.state = static_cast<std::uint8_t>(LoopState::kBalancing);
  heartbeat.unheard = 0;
  std::optional<ServiceNotifier> notifier(std::in_place, heartbeat, *log, 1000000, 0.5);
  EXPECT_TRUE(notifier->active());
  EXPECT_EQ(notifier->watchdog_usec(), 20000u);
  EXPECT_EQ(notifier->look_every(), std::chrono::milliseconds(10)) << "half the watchdog period";
  EXPECT_EQ(notifier->progress_cycles(), 5u) << "half of the 10 cycles of 1 ms in a look";

  const long starting = systemd.until("STATUS=starting: the loop has not run yet");
  EXPECT_GE(starting, 0);
  heartbeat.cycles += 1000;
  const long ready = systemd.until("READY=1");
  ASSERT_GE(ready, 0);
  EXPECT_EQ(systemd.heard()[static_cast<std::size_t>(ready)],
            "WATCHDOG=1\nREADY=1\nSTATUS=loop balancing\n");
  for (long i = 0; i < ready; ++i) {
    EXPECT_EQ(systemd.heard()[static_cast<std::size_t>(i)].find("WATCHDOG=1"), std::string::npos)
        << "no keep-alive before the loop ran";
  }
  const long stalled = systemd.until("STATUS=loop stalled", static_cast<std::size_t>(ready) + 1);
  ASSERT_EQ(stalled, ready + 1) << "the next look saw no cycle";
  // Nothing more comes while the cycles stand still: 200 ms of quiet ends the wait (a slow
  // machine only makes it longer), and none of it is a keep-alive.
  while (!systemd.next(200).empty()) {
  }
  for (std::size_t i = static_cast<std::size_t>(stalled); i < systemd.heard().size(); ++i)
    EXPECT_EQ(systemd.heard()[i].find("WATCHDOG=1"), std::string::npos) << systemd.heard()[i];
  const std::size_t quiet = systemd.heard().size();
  heartbeat.cycles += 1000;
  const long again = systemd.until("WATCHDOG=1", quiet);
  ASSERT_GE(again, 0);
  EXPECT_EQ(systemd.heard()[static_cast<std::size_t>(again)], "WATCHDOG=1\nSTATUS=loop balancing\n")
      << "running again; READY=1 was said once";
  const std::size_t before_stop = systemd.heard().size();
  notifier.reset();
  EXPECT_GE(systemd.until("STOPPING=1", before_stop), static_cast<long>(before_stop));
}

// rt.watchdog_progress: the share of a look's cycles that keeps the keep-alive going (a 20 ms
// watchdog is a look every 10 ms, 10 cycles of 1 ms), never less than one cycle.
TEST(ServiceNotifier, TheProgressItWantsIsTheConfiguredShareOfALooksCycles) {
  UnderSystemd under;
  NotifySocket& systemd = under.systemd;
  ASSERT_TRUE(systemd.ok());
  const auto log = std::make_shared<spdlog::logger>(
      "notifier-share-test", std::make_shared<spdlog::sinks::null_sink_mt>());
  const LoopHeartbeat heartbeat;
  for (const auto& [share, cycles] :
       {std::pair{0.5, 5u}, std::pair{1.0, 10u}, std::pair{0.3, 3u}, std::pair{0.001, 1u}}) {
    const ServiceNotifier n(heartbeat, *log, 1000000, share);
    EXPECT_EQ(n.progress_cycles(), cycles) << share;
  }
}

TEST(ServiceNotifier, OutsideSystemdNothingRuns) {
  const test::EnvironmentVariable socket("NOTIFY_SOCKET");
  socket.unset();
  const auto log = std::make_shared<spdlog::logger>(
      "notifier-off-test", std::make_shared<spdlog::sinks::null_sink_mt>());
  LoopHeartbeat heartbeat;
  const ServiceNotifier notifier(heartbeat, *log, 1000000, 0.5);
  EXPECT_FALSE(notifier.active());
}

TEST(DaemonLogger, TheJournalOnlyWhenJournalStreamNamesStderr) {
  struct stat st {};
  ASSERT_EQ(fstat(2, &st), 0);
  const test::EnvironmentVariable stream("JOURNAL_STREAM");
  const std::string dev = std::to_string(st.st_dev);
  stream.set(dev + ":" + std::to_string(st.st_ino));
  EXPECT_TRUE(stderr_is_the_journal());
  stream.set(dev + ":" + std::to_string(st.st_ino + 1));
  EXPECT_FALSE(stderr_is_the_journal()) << "a child whose stderr was redirected elsewhere";
  for (const std::string& bad :
       {std::string("not a stream"), std::string("-1:5"), std::string(" 1:2"),
        dev + ":" + std::to_string(st.st_ino) + "x"}) {
    stream.set(bad);
    EXPECT_FALSE(stderr_is_the_journal()) << bad;
  }
  stream.unset();
  EXPECT_FALSE(stderr_is_the_journal());
}

}  // namespace
}  // namespace balancer
