// balancerd's real-time set-up, as far as a test may take it (no SCHED_FIFO, no memory lock):
// the CPUs' wake-up latency request is held on /dev/cpu_dma_latency while the hold lives and
// withdrawn with it, and the calling thread can be kept off the loop's CPU.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <unistd.h>

#include <climits>
#include <cstdint>
#include <filesystem>
#include <string>
#include <thread>

#include "balancer/rt/realtime_setup.hpp"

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

TEST(RealtimeSetup, KeepsAThreadOffTheLoopsCpuWhereThereIsAnother) {
  if (std::thread::hardware_concurrency() < 2) GTEST_FAIL() << "needs 2 CPUs";
  std::thread t([] {
    EXPECT_FALSE(keep_off_cpu(-1));
    ASSERT_TRUE(keep_off_cpu(1));
    cpu_set_t cpus;
    ASSERT_EQ(sched_getaffinity(0, sizeof cpus, &cpus), 0);
    EXPECT_FALSE(CPU_ISSET(1, &cpus));
    EXPECT_TRUE(CPU_ISSET(0, &cpus));
    std::thread child([] {
      cpu_set_t inherited;
      ASSERT_EQ(sched_getaffinity(0, sizeof inherited, &inherited), 0);
      EXPECT_FALSE(CPU_ISSET(1, &inherited)) << "a thread it creates inherits it";
    });
    child.join();
    EXPECT_FALSE(keep_off_cpu(0)) << "never off its last CPU";
  });
  t.join();
}

}  // namespace
}  // namespace balancer
