// Where balancerd's loop runs and who takes the signals: the loop's own thread blocks them, the
// waiting thread takes SIGTERM (sent to the whole process, as systemd does), and a loop that does
// not end after it gets its stops from the waiting thread.
#include <gtest/gtest.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "balancer/rt/realtime/loop_thread.hpp"

namespace balancer {
namespace {

// The test process's signal mask back as it was.
class MaskRestored {
 public:
  MaskRestored() { pthread_sigmask(SIG_SETMASK, nullptr, &saved_); }
  ~MaskRestored() { pthread_sigmask(SIG_SETMASK, &saved_, nullptr); }
  MaskRestored(const MaskRestored&) = delete;
  MaskRestored& operator=(const MaskRestored&) = delete;

 private:
  sigset_t saved_;
};

bool blocked_here(int sig) {
  sigset_t now;
  pthread_sigmask(SIG_SETMASK, nullptr, &now);
  return sigismember(&now, sig) == 1;
}

TEST(LoopThread, TheLoopBlocksTheSignalsAndTheWaitingThreadTakesSigterm) {
  const MaskRestored restore;
  block_stop_signals();
  EXPECT_TRUE(blocked_here(SIGTERM));
  EXPECT_TRUE(blocked_here(SIGINT));
  EXPECT_FALSE(blocked_here(SIGABRT)) << "the watchdog's SIGABRT stays for the main thread";
  std::atomic<bool> stop{false};
  bool loop_blocks_abrt = false, loop_blocks_term = false, loop_blocks_int = false;
  std::thread::id loop_thread;
  int stalled = 0;
  run_loop_thread(
      stop,
      [&] {
        loop_thread = std::this_thread::get_id();
        loop_blocks_abrt = blocked_here(SIGABRT);
        loop_blocks_term = blocked_here(SIGTERM);
        loop_blocks_int = blocked_here(SIGINT);
        ::kill(::getpid(), SIGTERM);  // to the process, as systemctl stop does
        while (!stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      },
      std::chrono::milliseconds(60000), [&] { ++stalled; });
  EXPECT_TRUE(stop.load()) << "SIGTERM stopped the loop";
  EXPECT_NE(loop_thread, std::this_thread::get_id()) << "the loop had a thread of its own";
  EXPECT_TRUE(loop_blocks_abrt);
  EXPECT_TRUE(loop_blocks_term);
  EXPECT_TRUE(loop_blocks_int);
  EXPECT_EQ(stalled, 0) << "a loop that ends in time is not stalled";
  EXPECT_FALSE(blocked_here(SIGABRT)) << "the caller's mask is its own again";
}

// Each signal whose default action would end balancerd with the motors' last duty still applied
// stops it as SIGTERM does (the loop then sends its stops); the process survives each.
TEST(LoopThread, EveryStopSignalStopsTheLoopInsteadOfEndingTheProcess) {
  for (const int sig : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2}) {
    const MaskRestored restore;
    block_stop_signals();
    EXPECT_TRUE(blocked_here(sig)) << strsignal(sig);
    std::atomic<bool> stop{false};
    run_loop_thread(
        stop,
        [&] {
          ::kill(::getpid(), sig);  // to the process
          while (!stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        },
        std::chrono::milliseconds(60000), [] {});
    EXPECT_TRUE(stop.load()) << strsignal(sig);
  }
}

// A loop starved on its CPU sees the stop late: the waiting thread acts once, itself.
TEST(LoopThread, ALoopThatDoesNotEndAfterTheSignalGetsItsStopsFromTheWaitingThread) {
  const MaskRestored restore;
  block_stop_signals();
  std::atomic<bool> stop{false};
  std::atomic<int> stalled{0};
  std::thread::id stalled_on;
  run_loop_thread(
      stop,
      [&] {
        ::kill(::getpid(), SIGINT);
        while (!stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        while (stalled.load() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        std::this_thread::sleep_for(std::chrono::milliseconds(200));  // still not ending
      },
      std::chrono::milliseconds(20),
      [&] {
        stalled_on = std::this_thread::get_id();
        ++stalled;
      });
  EXPECT_EQ(stalled.load(), 1) << "once";
  EXPECT_EQ(stalled_on, std::this_thread::get_id());
}

TEST(LoopThread, WhatTheLoopThrowsIsRethrownOnTheWaitingThread) {
  const MaskRestored restore;
  block_stop_signals();
  std::atomic<bool> stop{false};
  EXPECT_THROW(run_loop_thread(
                   stop, [] { throw std::runtime_error("real-time set-up refused"); },
                   std::chrono::milliseconds(500), [] {}),
               std::runtime_error);
  EXPECT_FALSE(stop.load());
}

}  // namespace
}  // namespace balancer
