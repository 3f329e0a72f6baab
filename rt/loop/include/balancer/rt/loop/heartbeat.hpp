#pragma once
// What the loop shows the service manager's notifier (service_notifier.hpp) each cycle: that it
// runs, its state, and which devices it has not heard from yet. The RT thread writes, another
// thread reads; relaxed atomics, no lock.

#include <atomic>
#include <cstdint>

namespace balancer {

// Plain stores on the RT path: no lock inside the atomics on any target.
static_assert(std::atomic<std::uint64_t>::is_always_lock_free);
static_assert(std::atomic<std::uint32_t>::is_always_lock_free);

/// What READY waits for, one bit each: the IMU's two PGNs, each driver's four answers, the encoder.
namespace unheard {
inline constexpr std::uint32_t kImuRate = 1u << 0;     ///< ARI
inline constexpr std::uint32_t kImuAccel = 1u << 1;    ///< ACCS
inline constexpr std::uint32_t kEncoder = 1u << 2;     ///< a valid angle
inline constexpr std::uint32_t kLeftStatus = 1u << 3;  ///< STATUS
inline constexpr std::uint32_t kLeftTemp = 1u << 4;    ///< STATUS_4
inline constexpr std::uint32_t kLeftInput = 1u << 5;   ///< STATUS_5
inline constexpr std::uint32_t kLeftFault = 1u << 6;   ///< a fault-code answer
inline constexpr std::uint32_t kRightStatus = 1u << 7;
inline constexpr std::uint32_t kRightTemp = 1u << 8;
inline constexpr std::uint32_t kRightInput = 1u << 9;
inline constexpr std::uint32_t kRightFault = 1u << 10;
inline constexpr std::uint32_t kEveryDevice = (1u << 11) - 1;
}  // namespace unheard

struct LoopHeartbeat {
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<std::uint8_t> state{0};                         ///< LoopState
  std::atomic<std::uint32_t> unheard{unheard::kEveryDevice};  ///< unheard:: bits not heard yet
};

}  // namespace balancer
