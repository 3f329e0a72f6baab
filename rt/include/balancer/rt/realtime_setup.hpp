#pragma once
// balancerd's start-up, one audited sequence (ros2_control_node, cactus-rt): lock memory,
// no heap trimming or mmap, prefault the stack, SCHED_FIFO priority, CPU affinity, thread name.
// Set-up code: every step that fails throws std::runtime_error saying what to fix.

#include <functional>
#include <string>

#include "balancer/config/config.hpp"

namespace balancer {

/// `report` receives one line per step done (for the log).
void enter_realtime(const RtConfig& c, const std::string& thread_name,
                    const std::function<void(const std::string&)>& report);

}  // namespace balancer
