#pragma once
// ams AS5047P 14-bit magnetic encoder over SPI: 16-bit frames with even parity (bit 15), R/W
// (bit 14) or the error flag EF in replies, pipelined replies (each frame returns the answer to
// the previous command). shared/reference/protocols.md section 4 and 6.4.

#include <cstdint>

#include "balancer/drivers/spi_device.hpp"

namespace balancer::as5047p {

inline constexpr std::uint16_t kNop = 0x0000;
inline constexpr std::uint16_t kErrfl = 0x0001;
inline constexpr std::uint16_t kDiaagc = 0x3FFC;
inline constexpr std::uint16_t kDiaagcLf = 0x0100;  ///< DIAAGC bit 8: offset loop finished
inline constexpr std::uint16_t kAngleCom = 0x3FFF;
inline constexpr int kCountsPerTurn = 16384;

/// True when the 16-bit word has an even number of 1-bits.
[[nodiscard]] constexpr bool parity_ok(std::uint16_t w) noexcept {
  return __builtin_parity(w) == 0;
}
/// Bit 15 set so the word's parity is even.
[[nodiscard]] constexpr std::uint16_t with_parity(std::uint16_t w) noexcept {
  w &= 0x7FFF;
  return __builtin_parity(w) ? static_cast<std::uint16_t>(w | 0x8000) : w;
}
/// Read command for a register: R/W = 1, parity.
[[nodiscard]] constexpr std::uint16_t read_command(std::uint16_t address) noexcept {
  return with_parity(static_cast<std::uint16_t>(0x4000 | (address & 0x3FFF)));
}
/// A data reply for the simulator: EF and parity set as the part would.
[[nodiscard]] constexpr std::uint16_t data_reply(std::uint16_t data, bool error_flag) noexcept {
  return with_parity(static_cast<std::uint16_t>((error_flag ? 0x4000 : 0) | (data & 0x3FFF)));
}

struct Reply {
  bool parity_ok = false;
  bool error_flag = false;
  std::uint16_t data = 0;  ///< bits 13..0
};
[[nodiscard]] constexpr Reply decode(std::uint16_t w) noexcept {
  return {parity_ok(w), (w & 0x4000) != 0, static_cast<std::uint16_t>(w & 0x3FFF)};
}

}  // namespace balancer::as5047p

namespace balancer {

/// Motor-shaft angle from an AS5047P, unwrapped over turns.
/// Each read is one SPI message of two frames, ANGLECOM then DIAAGC: the reply to the second
/// frame is the angle latched at the end of the first, microseconds old; the reply to the first
/// is the DIAAGC of the previous read, whose LF bit (offset loop ready) a working chip always
/// sets. Replies with bad parity or EF are not used (counted); after EF the error register is
/// read, which clears it. A line stuck low reads 0x0000 everywhere, which would pass parity with
/// EF clear as angle 0: it fails the LF check instead. A line stuck high (0xFFFF) is rejected
/// too. Both are counted as stuck replies.
class As5047pEncoder {
 public:
  explicit As5047pEncoder(SpiDevice& spi) noexcept : spi_(spi) {}

  struct Reading {
    bool valid = false;
    double angle_rad = 0.0;    ///< unwrapped; the first valid reading sets the turn count to 0
    std::uint16_t counts = 0;  ///< 0..16383 within the turn
  };
  /// Realtime. Assumes less than half a turn between reads (8192 counts per ms: 491 rad/s).
  Reading read() noexcept;

  struct Counters {
    std::uint64_t reads = 0;
    std::uint64_t transfer_failures = 0;
    std::uint64_t parity_errors = 0;
    std::uint64_t error_flags = 0;
    std::uint64_t stuck_replies = 0;  ///< no LF in DIAAGC, or 0xFFFF: MISO stuck, not an angle
  };
  [[nodiscard]] const Counters& counters() const noexcept { return counters_; }
  [[nodiscard]] std::uint16_t last_error_register() const noexcept { return last_errfl_; }

 private:
  SpiDevice& spi_;
  Counters counters_;
  bool have_angle_ = false;
  bool clear_error_ = false;
  bool diaagc_pending_ = false;  ///< the previous message ended with a DIAAGC read
  std::int64_t turns_ = 0;
  std::uint16_t last_counts_ = 0;
  std::uint16_t last_errfl_ = 0;
};

}  // namespace balancer
