#pragma once
// The CAN bus as the loop sees it: batched non-blocking receive with receive timestamps, send
// that never blocks, the error state, counters and the load. Siblings: SocketCanBus (the kernel,
// socketcan_bus.hpp), InMemoryCanBus (tests, in_memory_can_bus.hpp) and SimTimeBus (rt/, the
// simulated clock of a lockstep run, over either).

#include <linux/can.h>
#include <linux/can/error.h>

#include <cstdint>
#include <span>

#include "balancer/drivers/can_bits.hpp"

namespace balancer {

/// Error classes worth a control loop's attention (protocols.md 5.4); LOSTARB and BUSERROR are
/// normal or flooding on a busy bus and can be added by configuration.
inline constexpr can_err_mask_t kDefaultErrorMask = CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL |
                                                    CAN_ERR_ACK | CAN_ERR_BUSOFF |
                                                    CAN_ERR_RESTARTED | CAN_ERR_CNT;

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

/// Pure: whether CAN_RAW would deliver `f` to a socket with these filters and error mask
/// (an empty filter list receives no data frames; CAN_INV_FILTER inverts one filter).
[[nodiscard]] bool passes_filters(const can_frame& f, std::span<const can_filter> filters,
                                  can_err_mask_t error_mask) noexcept;

struct RxFrame {
  can_frame frame;
  std::int64_t rx_time_ns;  ///< when it was received, on the bus's clock (CanBus::now_ns)
};

struct CanCounters {
  std::uint64_t rx_frames = 0;
  std::uint64_t kernel_drops = 0;  ///< SO_RXQ_OVFL (in memory: a full queue): frames dropped
  std::uint64_t rx_errors = 0;     ///< recvmmsg failures other than EAGAIN
  std::uint64_t rx_short = 0;      ///< messages shorter than a can_frame
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_enobufs = 0;  ///< interface queue full
  std::uint64_t tx_eagain = 0;
  std::uint64_t tx_errors = 0;        ///< any other send error (ENETDOWN, ...)
  std::uint64_t link_downs = 0;       ///< the interface went down or away (ENETDOWN, ENODEV...)
  std::uint64_t reopen_attempts = 0;  ///< while down: one try to reopen the socket per 100 ms
  std::uint64_t reopens = 0;          ///< tries that succeeded: the link is back
  // Before the loop began (discard_queued): not part of the counts above.
  std::uint64_t discarded_at_start = 0;     ///< frames queued during start-up, read and dropped
  std::uint64_t kernel_drops_at_start = 0;  ///< the socket queue overflowed during start-up
};

class CanBus {
 public:
  static constexpr std::size_t kMaxBatch = 64;
  virtual ~CanBus() = default;
  /// Realtime: everything queued, up to out.size() (<= kMaxBatch) frames, without blocking.
  /// Error frames are decoded into errors() and not returned.
  virtual std::size_t receive(std::span<RxFrame> out) noexcept = 0;
  /// Realtime: never blocks; a full queue is counted, not fatal. Returns whether it was sent.
  virtual bool send(const can_frame& f) noexcept = 0;
  /// Realtime: now, on the clock of the receive timestamps (SocketCAN: CLOCK_MONOTONIC; a
  /// lockstep run: the simulated time). A receive stamp is never later than the now that follows
  /// it, so an age that comes out negative is a broken clock, not a fresh device.
  [[nodiscard]] virtual std::int64_t now_ns() const noexcept = 0;
  [[nodiscard]] virtual const CanCounters& counters() const noexcept = 0;
  [[nodiscard]] virtual const CanErrorState& errors() const noexcept = 0;
  [[nodiscard]] virtual const BusLoadMeter& load() const noexcept = 0;
  /// False while the interface is down or gone: nothing is sent or received until it is back
  /// (SocketCanBus reopens its socket by itself; see there).
  [[nodiscard]] virtual bool link_up() const noexcept = 0;
};

}  // namespace balancer
