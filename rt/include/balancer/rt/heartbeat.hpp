#pragma once
// What the loop shows the service manager's notifier (service_notifier.hpp) each cycle: that it
// runs, its state, and whether every device has been heard from. The RT thread writes, another
// thread reads; relaxed atomics, no lock.

#include <atomic>
#include <cstdint>

namespace balancer {

// Plain stores on the RT path: no lock inside the atomics on any target.
static_assert(std::atomic<std::uint64_t>::is_always_lock_free);

struct LoopHeartbeat {
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<std::uint8_t> state{0};      ///< LoopState
  std::atomic<bool> devices_heard{false};  ///< the IMU, both drivers and the encoder, at least once
};

}  // namespace balancer
