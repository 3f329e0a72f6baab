#include "balancer/rt/realtime/emergency_stop.hpp"

#include <signal.h>
#include <sys/socket.h>
#include <time.h>

#include <atomic>

#include <cstdlib>
#include <exception>
#include <initializer_list>

namespace balancer {
namespace {

int g_fd = -1;
can_frame g_stop[2];
// Dekker's handshake between the loop (busy, then closed?) and a handler (closed, then busy?):
// sequentially consistent, so that one of the two always sees the other's store.
std::atomic<bool> g_closed{false};
std::atomic<bool> g_busy{false};
static_assert(std::atomic<bool>::is_always_lock_free);

// The handler's side: close, let a drive in flight finish (bounded: a loop starved in the middle
// of a send is not waited for; the process dies before it runs again), then the stops.
void close_the_gate_and_stop() noexcept {
  g_closed.store(true);
  timespec start{};
  clock_gettime(CLOCK_MONOTONIC, &start);
  for (;;) {
    if (!g_busy.load()) break;
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    if ((now.tv_sec - start.tv_sec) * 1000000000L + (now.tv_nsec - start.tv_nsec) > 100000000L)
      break;
  }
  send_emergency_stops();
}

extern "C" void on_fatal_signal(int sig) {
  close_the_gate_and_stop();
  ::signal(sig, SIG_DFL);  // then die of the same signal, with its core dump
  ::raise(sig);
}

[[noreturn]] void on_terminate() noexcept {
  close_the_gate_and_stop();
  ::signal(SIGABRT, SIG_DFL);
  std::abort();
}

}  // namespace

DriveGate::DriveGate() noexcept {
  g_busy.store(true);
  open_ = !g_closed.load();
}

DriveGate::~DriveGate() {
  g_busy.store(false);
}

void send_emergency_stops() noexcept {
  if (g_fd < 0) return;
  for (const can_frame& f : g_stop) (void)::send(g_fd, &f, sizeof f, MSG_DONTWAIT);
}

void arm_emergency_stop(int can_fd, const can_frame& left_stop,
                        const can_frame& right_stop) noexcept {
  g_fd = can_fd;
  g_stop[0] = left_stop;
  g_stop[1] = right_stop;
  std::set_terminate(on_terminate);
  struct sigaction sa {};
  sa.sa_handler = on_fatal_signal;
  sigemptyset(&sa.sa_mask);
  for (const int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) sigaction(sig, &sa, nullptr);
}

}  // namespace balancer
