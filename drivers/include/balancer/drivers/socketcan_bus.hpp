#pragma once
// A CAN_RAW socket set up like can-utils' candump: per-device filters, error frames, kernel
// receive timestamps, SO_RXQ_OVFL drop counts, batched non-blocking receive; send never blocks.
// When the interface goes down (ENETDOWN) or away (ENODEV, ENXIO: removed; a socket bound to it
// stays unbound even once an interface of that name is back), the link is down. A thread of its
// own (not the loop's: opening and closing a CAN socket takes the kernel's rtnl lock) then looks
// every 100 ms whether the interface is back up and, once it is, opens a new socket the same way
// and puts it in the old one's place (dup3: the descriptor number, which the crash stop and the
// lockstep wait hold, stays the same). The next receive() takes the link as up again.

#include <sys/socket.h>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "balancer/drivers/can_bus.hpp"

namespace balancer {

struct CanBusConfig {
  std::string interface = "can0";
  std::vector<can_filter> filters;  ///< empty = receive nothing but error frames
  can_err_mask_t error_mask = kDefaultErrorMask;
  int receive_buffer_bytes = 1 << 18;
  double bitrate_bps = 1e6;  ///< for the bus-load account only (vcan has none)
  /// The reopening thread's name (at most 15 characters): each program gives its own prefix.
  std::string reopen_thread_name = "can-reopen";
};

class SocketCanBus final : public CanBus {
 public:
  /// Set-up: throws std::runtime_error naming the interface and the step that failed (no such
  /// interface, interface down, a socket option refused). Starts the reopening thread, which
  /// looks at the link's state every 100 ms.
  explicit SocketCanBus(const CanBusConfig& c);
  ~SocketCanBus() override;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  /// Stamps on CLOCK_MONOTONIC: the kernel's software receive stamp (SO_TIMESTAMPNS, on
  /// CLOCK_REALTIME, the only clock SocketCAN stamps on) mapped through the two clocks' offset
  /// read at this call, and bounded by this call's start and the start of the last call that
  /// emptied the queue, between which the frame was queued. A step of CLOCK_REALTIME (NTP, an
  /// operator's `date -s`) so moves a stamp by at most the time between two receives, never by the
  /// step.
  std::size_t receive(std::span<RxFrame> out) noexcept override;
  /// Set-up, just before a loop begins: reads and drops everything queued since the socket was
  /// opened (stale for a controller, and too much for the queue if start-up was long), and
  /// moves those frames and the queue's drops so far to the *_at_start counters, so that the
  /// other counters and the load describe the loop's own time. Returns the frames dropped.
  std::uint64_t discard_queued() noexcept;
  bool send(const can_frame& f) noexcept override;
  [[nodiscard]] std::int64_t now_ns() const noexcept override;  ///< CLOCK_MONOTONIC

  [[nodiscard]] const CanCounters& counters() const noexcept override { return counters_; }
  [[nodiscard]] const CanErrorState& errors() const noexcept override { return errors_; }
  [[nodiscard]] const BusLoadMeter& load() const noexcept override { return load_; }
  [[nodiscard]] bool link_up() const noexcept override { return link_up_; }
  [[nodiscard]] const std::string& interface() const noexcept { return config_.interface; }
  [[nodiscard]] int fd() const noexcept { return fd_; }

  /// Sockets opened in the old one's place so far (any thread; counters() has it as of the last
  /// receive()).
  [[nodiscard]] std::uint64_t reopens_so_far() const noexcept { return reopens_.load(); }

  static constexpr std::chrono::milliseconds kReopenEvery{100};

 private:
  /// A socket set up as config_ says, or -1 with the step that failed (errno holds why).
  /// Realtime: syscalls only, no allocation.
  int open_socket(const char** failed_step) const noexcept;
  /// Whether the interface exists and is up, from sysfs: asking the kernel with SIOCGIFINDEX for
  /// a name that does not exist makes it try to load a module (modprobe netdev-NAME), which
  /// blocks the caller for the time a process takes to start.
  [[nodiscard]] bool interface_up() const noexcept;
  void link_lost() noexcept;
  /// The reopening thread: every kReopenEvery, a try if the link is lost.
  void reopen_while_lost();
  bool try_reopen() noexcept;

  CanBusConfig config_;
  std::array<char, 64> sysfs_flags_{};  ///< /sys/class/net/IFACE/flags
  bool sysfs_ = false;                  ///< it was there at set-up
  int fd_ = -1;
  bool link_up_ = true;  ///< the loop's view, changed only by the loop
  /// Between the loop and the reopening thread: the loop sets kLost, the thread kReopened once
  /// the new socket is in place, the loop kUp once it has seen that.
  enum class Link { kUp, kLost, kReopened };
  std::atomic<Link> link_{Link::kUp};
  std::atomic<std::uint64_t> reopen_attempts_{0}, reopens_{0};
  int retired_fd_ = -1;  ///< the replaced socket, closed by the thread once the loop took the new
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;  ///< under wake_mutex_
  std::thread reopener_;
  CanCounters counters_;
  CanErrorState errors_;
  BusLoadMeter load_;
  std::uint32_t last_drop_count_ = 0;
  bool drops_before_start_pending_ = false;
  std::int64_t drained_ns_ = 0;  ///< CLOCK_MONOTONIC at the start of the last receive() that
                                 ///< emptied the queue: every frame after it was queued later
  // Buffers of the batched receive, set up once (as candump does).
  std::array<can_frame, kMaxBatch> frames_{};
  std::array<iovec, kMaxBatch> iov_{};
  std::array<mmsghdr, kMaxBatch> msgs_{};
  static constexpr std::size_t kControlBytes = 128;
  std::array<std::array<char, kControlBytes>, kMaxBatch> control_{};
};

}  // namespace balancer
