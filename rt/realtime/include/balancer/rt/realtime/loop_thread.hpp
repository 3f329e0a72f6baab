#pragma once
// Where balancerd's RT loop runs, and who takes the signals. The loop gets a thread of its own that
// blocks every asynchronous signal; the stop signals (SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGUSR1,
// SIGUSR2: each a request to stop) are blocked in every thread and taken by the main thread alone
// (sigtimedwait), which also keeps SIGABRT (systemd's watchdog) deliverable.
// So a loop starved on its CPU (a busier SCHED_FIFO thread) does not hold up the signals: the
// crash handler's stops (SIGABRT) and the stop on SIGTERM are sent from a thread that can run.

#include <atomic>
#include <chrono>
#include <functional>

namespace balancer {

/// Set-up, first thing in main(), before any thread starts (threads inherit the mask): the stop
/// signals are blocked everywhere, to be taken by run_loop_thread()'s wait.
void block_stop_signals();

/// Runs `loop` on a new thread that blocks SIGINT, SIGTERM, SIGABRT, SIGHUP, SIGQUIT, SIGUSR1 and
/// SIGUSR2, and waits meanwhile for the stop signals (all of those but SIGABRT): the first sets
/// `stop` (which `loop` watches);
/// if `loop` has not returned `grace` later, `on_stalled` runs once, on the calling thread. Returns
/// when `loop` has, and rethrows what it threw.
void run_loop_thread(std::atomic<bool>& stop, const std::function<void()>& loop,
                     std::chrono::milliseconds grace, const std::function<void()>& on_stalled);

}  // namespace balancer
