// balancerd's real-time set-up, as far as a test may take it (no SCHED_FIFO, no memory lock):
// the CPUs' wake-up latency request is held on /dev/cpu_dma_latency while the hold lives and
// withdrawn with it (where this user may write the device; where not, the set-up refuses and
// names the fix), and the calling thread can be kept off the loop's CPU.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdint>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "balancer/rt/realtime/realtime_setup.hpp"

namespace balancer {
namespace {

// The descriptors of this process open on the file.
int open_on(const std::string& path) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/fd")) {
    std::error_code ec;
    if (std::filesystem::read_symlink(e.path(), ec) == path) ++n;
  }
  return n;
}

// The kernel's current target: the smallest request of all holders (reading the device).
std::int32_t cpu_latency_target_us() {
  const int fd = ::open("/dev/cpu_dma_latency", O_RDONLY | O_CLOEXEC);
  std::int32_t v = INT32_MIN;
  if (fd >= 0) {
    if (::read(fd, &v, sizeof v) != static_cast<ssize_t>(sizeof v)) v = INT32_MIN;
    ::close(fd);
  }
  return v;
}

RtConfig unprivileged() {
  RtConfig c;
  c.scheduling = "other";
  c.lock_memory = false;
  c.stack_prefault_bytes = 0;
  c.cpu = -1;
  return c;
}

TEST(RealtimeSetup, HoldsTheCpuLatencyRequestWhileItsHoldLives) {
  RtConfig c = unprivileged();
  c.cpu_dma_latency_us = 7;
  if (::access("/dev/cpu_dma_latency", W_OK) != 0) {  // not root, no udev rule, no device
    const bool missing = errno == ENOENT;
    try {
      (void)enter_realtime(c, "test-rt", [](const std::string&) {});
      ADD_FAILURE() << "the set-up went on without the request it was asked for";
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      EXPECT_NE(
          what.find(missing ? "this system has no such device" : "give the service write access"),
          std::string::npos)
          << what;
      EXPECT_NE(what.find("rt.cpu_dma_latency_us: -1"), std::string::npos) << what;
    }
    EXPECT_EQ(open_on("/dev/cpu_dma_latency"), 0);
    return;
  }
  std::string said;
  {
    const RealtimeHold hold =
        enter_realtime(c, "test-rt", [&](const std::string& s) { said += s + '\n'; });
    EXPECT_TRUE(hold.holds_cpu_latency());
    EXPECT_EQ(open_on("/dev/cpu_dma_latency"), 1);
    const std::int32_t target = cpu_latency_target_us();
    EXPECT_GE(target, 0);
    EXPECT_LE(target, 7)
        << "the kernel's target is at most our request (another holder may ask less)";
    EXPECT_NE(said.find("CPU wake-up latency held at 7 us"), std::string::npos) << said;
  }
  EXPECT_EQ(open_on("/dev/cpu_dma_latency"), 0) << "released with the hold";
  c.cpu_dma_latency_us = -1;
  const RealtimeHold none = enter_realtime(c, "test-rt", [](const std::string&) {});
  EXPECT_FALSE(none.holds_cpu_latency());
  EXPECT_EQ(open_on("/dev/cpu_dma_latency"), 0);
}

// On the CPUs this process may use, whichever they are: the thread leaves the one it is kept
// off, keeps the others, and a thread it creates inherits that; never off its last one.
TEST(RealtimeSetup, KeepsAThreadOffTheLoopsCpuWhereThereIsAnother) {
  cpu_set_t mine;
  ASSERT_EQ(sched_getaffinity(0, sizeof mine, &mine), 0);
  std::vector<int> cpus;
  for (int i = 0; i < CPU_SETSIZE; ++i)
    if (CPU_ISSET(i, &mine)) cpus.push_back(i);
  ASSERT_GE(cpus.size(), 2u) << "this test needs two CPUs it may run on";
  const int loop_cpu = cpus.back();
  std::thread t([&] {
    EXPECT_FALSE(keep_off_cpu(-1));
    ASSERT_TRUE(keep_off_cpu(loop_cpu));
    cpu_set_t now;
    ASSERT_EQ(sched_getaffinity(0, sizeof now, &now), 0);
    EXPECT_FALSE(CPU_ISSET(loop_cpu, &now));
    EXPECT_EQ(CPU_COUNT(&now), static_cast<int>(cpus.size()) - 1) << "every other CPU kept";
    std::thread child([&] {
      cpu_set_t inherited;
      ASSERT_EQ(sched_getaffinity(0, sizeof inherited, &inherited), 0);
      EXPECT_FALSE(CPU_ISSET(loop_cpu, &inherited)) << "a thread it creates inherits it";
    });
    child.join();
    for (std::size_t i = 1; i + 1 < cpus.size(); ++i) ASSERT_TRUE(keep_off_cpu(cpus[i]));
    EXPECT_FALSE(keep_off_cpu(cpus.front())) << "never off its last CPU";
    ASSERT_EQ(sched_getaffinity(0, sizeof now, &now), 0);
    EXPECT_EQ(CPU_COUNT(&now), 1);
    EXPECT_TRUE(CPU_ISSET(cpus.front(), &now));
  });
  t.join();
}

}  // namespace
}  // namespace balancer
