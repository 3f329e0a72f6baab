// The abnormal-exit latch on a real file system: a run that does not release it leaves it, and
// the next start sees it; a clean end or the operator's command removes it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "balancer/rt/realtime/exit_latch.hpp"

namespace balancer {
namespace {

TEST(ExitLatch, ARunThatDoesNotEndCleanlyLeavesItForTheNextStart) {
  const std::string dir = ::testing::TempDir() + "latch-" + std::to_string(getpid());
  const std::string path = dir + "/run/abnormal-exit";
  std::filesystem::remove_all(dir);
  {
    const ExitLatch first(path);  // creates the folder too
    EXPECT_FALSE(first.was_left());
    EXPECT_TRUE(std::filesystem::exists(path)) << "present while running";
  }  // no release: what a crash, SIGKILL or watchdog leaves
  EXPECT_TRUE(std::filesystem::exists(path));
  {
    ExitLatch second(path);
    EXPECT_TRUE(second.was_left()) << "the next start comes up disarmed";
    second.release();
    EXPECT_FALSE(std::filesystem::exists(path)) << "a clean end removes it";
  }
  {
    const ExitLatch third(path);
    EXPECT_FALSE(third.was_left());
  }
  EXPECT_TRUE(ExitLatch::clear(path)) << "the operator's command";
  EXPECT_FALSE(ExitLatch::clear(path)) << "nothing left to clear";
  std::filesystem::remove_all(dir);
}

TEST(ExitLatch, AnUnwritablePlaceIsNamed) {
  try {
    const ExitLatch l("/proc/balancer-latch/abnormal-exit");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("rt.latch_file /proc/balancer-latch/abnormal-exit"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace balancer
