#pragma once
// A CAN_RAW socket set up like can-utils' candump: per-device filters, error frames, kernel
// receive timestamps, SO_RXQ_OVFL drop counts, batched non-blocking receive; send never blocks.

#include <linux/can.h>
#include <linux/can/error.h>
#include <sys/socket.h>

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "balancer/drivers/can_bits.hpp"

namespace balancer {

/// Error classes worth a control loop's attention (protocols.md 5.4); LOSTARB and BUSERROR are
/// normal or flooding on a busy bus and can be added by configuration.
inline constexpr can_err_mask_t kDefaultErrorMask = CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL |
                                                    CAN_ERR_ACK | CAN_ERR_BUSOFF |
                                                    CAN_ERR_RESTARTED | CAN_ERR_CNT;

struct CanBusConfig {
  std::string interface = "can0";
  std::vector<can_filter> filters;  ///< empty = receive nothing but error frames
  can_err_mask_t error_mask = kDefaultErrorMask;
  int receive_buffer_bytes = 1 << 18;
  double bitrate_bps = 1e6;  ///< for the bus-load account only (vcan has none)
};

/// What error frames have said, decoded (linux/can/error.h).
struct CanErrorState {
  enum class Level : std::uint8_t { kActive, kWarning, kPassive, kBusOff };
  Level level = Level::kActive;
  std::uint64_t error_frames = 0;
  std::uint64_t bus_off = 0;
  std::uint64_t controller_problems = 0;  ///< any CAN_ERR_CRTL
  std::uint64_t rx_overflows = 0;         ///< controller-level RX overflow (data[1] 0x01)
  std::uint64_t tx_overflows = 0;
  std::uint64_t lost_arbitration = 0;
  std::uint64_t protocol_violations = 0;
  std::uint64_t tx_timeouts = 0;
  std::uint64_t no_ack = 0;
  std::uint64_t restarts = 0;
  std::uint8_t tx_error_counter = 0;
  std::uint8_t rx_error_counter = 0;
};
/// Pure: fold one error frame (CAN_ERR_FLAG set) into the state.
void decode_error_frame(const can_frame& f, CanErrorState& s) noexcept;
[[nodiscard]] const char* to_string(CanErrorState::Level l) noexcept;

struct RxFrame {
  can_frame frame;
  std::int64_t rx_time_ns;  ///< kernel software RX timestamp, CLOCK_REALTIME
};

struct CanCounters {
  std::uint64_t rx_frames = 0;
  std::uint64_t kernel_drops = 0;  ///< SO_RXQ_OVFL: frames the socket queue dropped
  std::uint64_t rx_errors = 0;     ///< recvmmsg failures other than EAGAIN
  std::uint64_t rx_short = 0;      ///< messages shorter than a can_frame
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_enobufs = 0;  ///< interface queue full
  std::uint64_t tx_eagain = 0;
  std::uint64_t tx_errors = 0;  ///< any other send error (ENETDOWN, ...)
  // Before the loop began (discard_queued): not part of the counts above.
  std::uint64_t discarded_at_start = 0;     ///< frames queued during start-up, read and dropped
  std::uint64_t kernel_drops_at_start = 0;  ///< the socket queue overflowed during start-up
};

class SocketCanBus {
 public:
  static constexpr std::size_t kMaxBatch = 64;
  /// Set-up: throws std::runtime_error naming the interface and the step that failed (no such
  /// interface, interface down, a socket option refused).
  explicit SocketCanBus(const CanBusConfig& c);
  ~SocketCanBus();
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  /// Realtime: everything queued, up to out.size() (<= kMaxBatch) frames, without blocking.
  /// Error frames are decoded into errors() and not returned.
  std::size_t receive(std::span<RxFrame> out) noexcept;
  /// Set-up, just before a loop begins: reads and drops everything queued since the socket was
  /// opened (stale for a controller, and too much for the queue if start-up was long), and
  /// moves those frames and the queue's drops so far to the *_at_start counters, so that the
  /// other counters and the load describe the loop's own time. Returns the frames dropped.
  std::uint64_t discard_queued() noexcept;
  /// Realtime: never blocks; a full queue is counted, not fatal. Returns whether it was sent.
  bool send(const can_frame& f) noexcept;

  [[nodiscard]] const CanCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const CanErrorState& errors() const noexcept { return errors_; }
  [[nodiscard]] const BusLoadMeter& load() const noexcept { return load_; }
  [[nodiscard]] const std::string& interface() const noexcept { return interface_; }
  [[nodiscard]] int fd() const noexcept { return fd_; }

 private:
  std::string interface_;
  int fd_ = -1;
  CanCounters counters_;
  CanErrorState errors_;
  BusLoadMeter load_;
  std::uint32_t last_drop_count_ = 0;
  bool drops_before_start_pending_ = false;
  // Buffers of the batched receive, set up once (as candump does).
  std::array<can_frame, kMaxBatch> frames_{};
  std::array<iovec, kMaxBatch> iov_{};
  std::array<mmsghdr, kMaxBatch> msgs_{};
  static constexpr std::size_t kControlBytes = 128;
  std::array<std::array<char, kControlBytes>, kMaxBatch> control_{};
};

}  // namespace balancer
