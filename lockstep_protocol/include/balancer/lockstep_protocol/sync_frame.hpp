#pragma once
// The SYNC frame of a lockstep simulation (balancer-sim --lockstep, balancerd --sim-time): the
// only frame that carries time. Standard 11-bit id 0x080, as CANopen's SYNC (CiA 301), with the
// simulated period's number as its payload (8 bytes, big-endian; CANopen's own SYNC has at most a
// 1-byte counter). Device payloads stay what the real devices send.

#include <linux/can.h>

#include <cstdint>
#include <optional>

namespace balancer::sync_frame {

inline constexpr canid_t kId = 0x080;

/// The SYNC that opens period `n` (its world time is n * control.period_s).
[[nodiscard]] constexpr can_frame encode(std::uint64_t n) noexcept {
  can_frame f{};
  f.can_id = kId;
  f.len = 8;
  for (int i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(n >> (56 - 8 * i));
  return f;
}

/// The period number of a SYNC; nothing for any other frame (an extended, RTR or error frame
/// with id 0x080 is not a SYNC, nor is one of another length).
[[nodiscard]] constexpr std::optional<std::uint64_t> decode(const can_frame& f) noexcept {
  if (f.can_id != kId || f.len != 8) return std::nullopt;
  std::uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n = (n << 8) | f.data[i];
  return n;
}

/// The receive filter for SYNC frames alone.
inline constexpr can_filter kFilter = {kId, CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_SFF_MASK};

}  // namespace balancer::sync_frame
