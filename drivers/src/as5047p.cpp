#include "balancer/drivers/as5047p.hpp"

#include <numbers>

namespace balancer {

As5047pEncoder::Reading As5047pEncoder::read() noexcept {
  ++counters_.reads;
  if (clear_error_) {
    // ERRFL read, then NOP-as-angle: the second reply is ERRFL's content (cleared by the read).
    const std::uint16_t tx[2] = {as5047p::read_command(as5047p::kErrfl),
                                 as5047p::read_command(as5047p::kDiaagc)};
    std::uint16_t rx[2] = {};
    if (spi_.transfer(tx, rx)) {
      const as5047p::Reply r = as5047p::decode(rx[1]);
      if (r.parity_ok) last_errfl_ = r.data;
      clear_error_ = false;
      diaagc_pending_ = true;
    } else {
      ++counters_.transfer_failures;
      diaagc_pending_ = false;
    }
    return {};
  }
  const std::uint16_t tx[2] = {as5047p::read_command(as5047p::kAngleCom),
                               as5047p::read_command(as5047p::kDiaagc)};
  std::uint16_t rx[2] = {};
  if (!spi_.transfer(tx, rx)) {
    ++counters_.transfer_failures;
    diaagc_pending_ = false;  // what the chip holds for the next frame is unknown
    return {};
  }
  // A DIAAGC reply that is a clean word (parity, no EF) without LF: no chip drives the line.
  const as5047p::Reply diag = as5047p::decode(rx[0]);
  const bool lf_missing = diaagc_pending_ && diag.parity_ok && !diag.error_flag &&
                          (diag.data & as5047p::kDiaagcLf) == 0;
  diaagc_pending_ = true;
  if (lf_missing || rx[0] == 0xFFFF || rx[1] == 0xFFFF) {
    ++counters_.stuck_replies;
    return {};
  }
  const as5047p::Reply r = as5047p::decode(rx[1]);
  if (!r.parity_ok) {
    ++counters_.parity_errors;
    return {};
  }
  if (r.error_flag) {
    ++counters_.error_flags;
    clear_error_ = true;
    return {};
  }
  if (have_angle_) {
    int delta = static_cast<int>(r.data) - static_cast<int>(last_counts_);
    if (delta > as5047p::kCountsPerTurn / 2) --turns_;
    if (delta < -as5047p::kCountsPerTurn / 2) ++turns_;
  }
  have_angle_ = true;
  last_counts_ = r.data;
  const double counts = static_cast<double>(turns_ * as5047p::kCountsPerTurn + r.data);
  return {true, counts * (2.0 * std::numbers::pi / as5047p::kCountsPerTurn), r.data};
}

}  // namespace balancer
