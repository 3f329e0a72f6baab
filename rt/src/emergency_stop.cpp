#include "balancer/rt/emergency_stop.hpp"

#include <signal.h>
#include <sys/socket.h>

#include <cstdlib>
#include <exception>
#include <initializer_list>

namespace balancer {
namespace {

int g_fd = -1;
can_frame g_stop[2];

extern "C" void on_fatal_signal(int sig) {
  send_emergency_stops();
  ::signal(sig, SIG_DFL);  // then die of the same signal, with its core dump
  ::raise(sig);
}

[[noreturn]] void on_terminate() noexcept {
  send_emergency_stops();
  ::signal(SIGABRT, SIG_DFL);
  std::abort();
}

}  // namespace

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
