#pragma once
// A CAN bus in memory, for the logic above the bus tested without a kernel (moteus' Transport
// with its pipe-backed test constructor): the test delivers frames with the receive time it
// chooses, filtered as CAN_RAW filters them, into a bounded queue that drops what does not fit
// (counted, as the kernel's socket queue does); what the loop sends is kept for the test to take.
// Time is passed in: now_ns() is what the test set.

#include <cstdint>
#include <vector>

#include "balancer/drivers/can_bus.hpp"

namespace balancer {

struct InMemoryCanBusConfig {
  std::vector<can_filter> filters;  ///< empty = receive nothing but error frames
  can_err_mask_t error_mask = kDefaultErrorMask;
  std::size_t queue_frames = 1024;  ///< receive queue; a delivery beyond it is dropped
  std::size_t sent_frames = 4096;   ///< kept until take_sent(); beyond, a send fails (ENOBUFS)
  double bitrate_bps = 1e6;
  /// If >= 0, every frame sent is also written to this descriptor (one can_frame per write, as
  /// on a CAN_RAW socket): a socketpair end lets another process see the frames, also those
  /// written after this one died.
  int mirror_fd = -1;
};

class InMemoryCanBus final : public CanBus {
 public:
  explicit InMemoryCanBus(InMemoryCanBusConfig c);

  // The world's side (tests; not realtime).
  /// Queue a frame as received at rx_time_ns: data frames through the filters, error frames
  /// through the error mask. False if filtered out or dropped (the queue was full).
  bool deliver(const can_frame& f, std::int64_t rx_time_ns);
  void set_now(std::int64_t t_ns) noexcept { now_ = t_ns; }
  /// Everything sent since the last call, oldest first.
  [[nodiscard]] std::vector<can_frame> take_sent();
  /// The same without a copy (no allocation): what was sent since the last clear_sent().
  [[nodiscard]] std::span<const can_frame> sent() const noexcept { return sent_; }
  void clear_sent() noexcept { sent_.clear(); }
  /// The next n sends fail as on a full interface queue (ENOBUFS, counted as tx_enobufs).
  void fail_next_sends(std::size_t n) noexcept { failing_sends_ = n; }
  /// The interface goes down or comes back: while down, sends fail (counted as tx_errors).
  void set_link_up(bool up) noexcept {
    if (link_up_ && !up) ++counters_.link_downs;
    if (!link_up_ && up) ++counters_.reopens;
    link_up_ = up;
  }

  std::size_t receive(std::span<RxFrame> out) noexcept override;
  bool send(const can_frame& f) noexcept override;
  [[nodiscard]] std::int64_t now_ns() const noexcept override { return now_; }
  [[nodiscard]] const CanCounters& counters() const noexcept override { return counters_; }
  [[nodiscard]] const CanErrorState& errors() const noexcept override { return errors_; }
  [[nodiscard]] const BusLoadMeter& load() const noexcept override { return load_; }
  [[nodiscard]] bool link_up() const noexcept override { return link_up_; }

 private:
  InMemoryCanBusConfig c_;
  bool link_up_ = true;
  std::vector<RxFrame> queue_;  // a ring of c_.queue_frames slots
  std::size_t head_ = 0;
  std::size_t queued_ = 0;
  std::vector<can_frame> sent_;  // capacity c_.sent_frames, reserved once
  std::size_t failing_sends_ = 0;
  std::int64_t now_ = 0;
  CanCounters counters_;
  CanErrorState errors_;
  BusLoadMeter load_;
};

}  // namespace balancer
