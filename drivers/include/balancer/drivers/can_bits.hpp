#pragma once
// Bus-time accounting for classical CAN (vcan has infinite bandwidth; a real bus does not).

#include <linux/can.h>

#include <cstdint>

namespace balancer {

/// Worst-case length of a classical CAN frame on the wire, with bit stuffing and the 3-bit
/// interframe space: SFF 55 + 10n, EFF 80 + 10n bits for n data bytes (can-utils canframelen,
/// after Davis et al. 2007). Realtime.
[[nodiscard]] constexpr unsigned worst_case_frame_bits(const can_frame& f) noexcept {
  const unsigned n = f.len > 8 ? 8u : f.len;
  const bool rtr = (f.can_id & CAN_RTR_FLAG) != 0;
  const unsigned data = rtr ? 0u : n;
  return ((f.can_id & CAN_EFF_FLAG) ? 80u : 55u) + 10u * data;
}

/// Bits seen over a window, as a fraction of the bit rate. Realtime (plain counters).
class BusLoadMeter {
 public:
  explicit BusLoadMeter(double bitrate_bps) noexcept : bitrate_(bitrate_bps) {}
  void add(const can_frame& f) noexcept {
    bits_ += worst_case_frame_bits(f);
    ++frames_;
  }
  /// Load over `seconds` of traffic counted so far.
  [[nodiscard]] double load(double seconds) const noexcept {
    return seconds > 0.0 ? static_cast<double>(bits_) / (bitrate_ * seconds) : 0.0;
  }
  [[nodiscard]] std::uint64_t bits() const noexcept { return bits_; }
  [[nodiscard]] std::uint64_t frames() const noexcept { return frames_; }
  [[nodiscard]] double bitrate_bps() const noexcept { return bitrate_; }

 private:
  double bitrate_;
  std::uint64_t bits_ = 0;
  std::uint64_t frames_ = 0;
};

}  // namespace balancer
