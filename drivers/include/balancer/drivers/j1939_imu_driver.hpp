#pragma once
// The IMU on the CAN bus: the newest angular rate and acceleration from one J1939 source
// address, with their kernel receive times and a count of every frame that was not used.

#include <array>
#include <cstdint>
#include <span>

#include "balancer/drivers/j1939_imu.hpp"

namespace balancer {

class J1939Imu {
 public:
  explicit J1939Imu(std::uint8_t source_address) noexcept;
  /// Realtime. Consumes ARI and ACCS frames of our source address; returns whether it did.
  bool on_frame(const can_frame& f, std::int64_t rx_time_ns) noexcept;

  struct Counters {
    std::uint64_t rate_frames = 0;
    std::uint64_t accel_frames = 0;
    std::uint64_t rejected = 0;  ///< bad length, not available, sensor error
  };
  [[nodiscard]] const j1939::AngularRate& rate() const noexcept { return rate_; }
  [[nodiscard]] const j1939::Acceleration& acceleration() const noexcept { return accel_; }
  [[nodiscard]] std::int64_t rate_time_ns() const noexcept { return rate_ns_; }
  [[nodiscard]] std::int64_t accel_time_ns() const noexcept { return accel_ns_; }
  [[nodiscard]] const Counters& counters() const noexcept { return counters_; }
  [[nodiscard]] std::span<const can_filter> filters() const noexcept { return filters_; }

 private:
  std::uint8_t sa_;
  j1939::AngularRate rate_;
  j1939::Acceleration accel_;
  std::int64_t rate_ns_ = 0;
  std::int64_t accel_ns_ = 0;
  Counters counters_;
  std::array<can_filter, 2> filters_;
};

}  // namespace balancer
