#pragma once
// balancerd's start-up, one audited sequence (ros2_control_node, cactus-rt, cyclictest): lock
// memory, no heap trimming or mmap, prefault the stack, hold the CPUs' wake-up latency request,
// no timer slack, SCHED_FIFO priority, CPU affinity, thread name. Set-up code: every step that
// fails throws std::runtime_error saying what to fix.

#include <functional>
#include <string>

#include "balancer/rt/realtime/rt_config.hpp"

namespace balancer {

/// What the loop holds while it runs: the PM QoS request on /dev/cpu_dma_latency (as cyclictest
/// holds it), withdrawn when this closes it.
class RealtimeHold {
 public:
  RealtimeHold() = default;
  explicit RealtimeHold(int cpu_latency_fd) noexcept : fd_(cpu_latency_fd) {}
  RealtimeHold(RealtimeHold&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  RealtimeHold& operator=(RealtimeHold&& o) noexcept;
  RealtimeHold(const RealtimeHold&) = delete;
  RealtimeHold& operator=(const RealtimeHold&) = delete;
  ~RealtimeHold();
  [[nodiscard]] bool holds_cpu_latency() const noexcept { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

/// `report` receives one line per step done (for the log). Keep the result for the loop's life.
[[nodiscard]] RealtimeHold enter_realtime(const RtConfig& c, const std::string& thread_name,
                                          const std::function<void(const std::string&)>& report);

/// The calling thread (and every thread it creates later) off `cpu`, the loop's, where it may run
/// on another; nothing if cpu < 0 or it is the only one. Not an error if refused: returns false.
bool keep_off_cpu(int cpu) noexcept;

}  // namespace balancer
