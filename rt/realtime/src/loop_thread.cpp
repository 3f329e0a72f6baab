#include "balancer/rt/realtime/loop_thread.hpp"

#include <pthread.h>
#include <signal.h>

#include <cerrno>
#include <cstring>
#include <exception>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <thread>

namespace balancer {
namespace {

sigset_t set_of(std::initializer_list<int> signals) {
  sigset_t s;
  sigemptyset(&s);
  for (const int sig : signals) sigaddset(&s, sig);
  return s;
}

// Every asynchronous signal whose default action ends the process and that someone sends to stop
// it: each ends balancerd as SIGTERM does, with stops on the bus (their default action would end
// it with the motors' last duty still applied).
const sigset_t kStopSignals = set_of({SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2});
const sigset_t kNotForTheLoop =
    set_of({SIGINT, SIGTERM, SIGABRT, SIGHUP, SIGQUIT, SIGUSR1, SIGUSR2});

void block(const sigset_t& s) {
  if (const int rc = pthread_sigmask(SIG_BLOCK, &s, nullptr); rc != 0)
    throw std::runtime_error(std::string("pthread_sigmask: ") + std::strerror(rc));
}

}  // namespace

void block_stop_signals() {
  block(kStopSignals);
}

void run_loop_thread(std::atomic<bool>& stop, const std::function<void()>& loop,
                     std::chrono::milliseconds grace, const std::function<void()>& on_stalled) {
  std::atomic<bool> done{false};
  std::exception_ptr failure;
  // The mask is inherited: set it around the thread's creation, so that it holds from its start.
  sigset_t before;
  pthread_sigmask(SIG_SETMASK, nullptr, &before);
  block(kNotForTheLoop);
  std::thread rt([&] {
    try {
      loop();
    } catch (...) {
      failure = std::current_exception();
    }
    done.store(true);
  });
  pthread_sigmask(SIG_SETMASK, &before, nullptr);

  using Clock = std::chrono::steady_clock;
  Clock::time_point asked{};
  bool stalled_told = false;
  const timespec tick{0, 50'000'000};
  while (!done.load()) {
    const int sig = sigtimedwait(&kStopSignals, nullptr, &tick);
    if (sig > 0 && !stop.exchange(true)) asked = Clock::now();  // one of kStopSignals
    if (stop.load() && !stalled_told && !done.load() && Clock::now() - asked > grace) {
      stalled_told = true;
      on_stalled();
    }
  }
  rt.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace balancer
