#pragma once
// The simulator's AS5047P: answers the frames balancerd's SocketSpi sends, with the part's
// pipelining, parity and error flag, from the angle the physics thread publishes.

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

namespace balancer {

/// One AS5047P: each frame returns the register the previous frame addressed.
class As5047pModel {
 public:
  /// Realtime. One 16-bit frame in, one out.
  std::uint16_t exchange(std::uint16_t command, std::uint16_t angle_counts) noexcept;
  [[nodiscard]] std::uint64_t parity_errors() const noexcept { return parity_errors_; }

 private:
  std::uint16_t pending_ = 0;
  bool error_ = false;
  std::uint64_t parity_errors_ = 0;
};

/// What the encoder's SPI line does to every reply (balancer-sim --fault encoder-...).
enum class EncoderLine : std::uint8_t {
  kHealthy,
  kParity,     ///< the parity bit flipped
  kErrorFlag,  ///< EF set (parity kept right)
  kStuckLow,   ///< MISO stuck low: 0x0000
  kStuckHigh,  ///< MISO stuck high: 0xFFFF
};
/// A reply as it reaches the master over a line in that state.
[[nodiscard]] std::uint16_t on_line(std::uint16_t reply, EncoderLine line) noexcept;

/// A SOCK_SEQPACKET server at `path` serving one client at a time on its own thread.
class As5047pServer {
 public:
  explicit As5047pServer(const std::string& path);  ///< throws std::runtime_error naming the path
  ~As5047pServer();
  As5047pServer(const As5047pServer&) = delete;
  As5047pServer& operator=(const As5047pServer&) = delete;
  /// Set by the physics loop each period: the angle within the turn, 0..16383, and the line.
  void publish(std::uint16_t counts, EncoderLine line = EncoderLine::kHealthy) noexcept {
    counts_.store(counts, std::memory_order_relaxed);
    line_.store(line, std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint64_t messages() const noexcept { return messages_.load(); }

 private:
  void serve();
  std::string path_;
  int listen_fd_ = -1;
  std::atomic<bool> running_{true};
  std::atomic<std::uint16_t> counts_{0};
  std::atomic<EncoderLine> line_{EncoderLine::kHealthy};
  std::atomic<std::uint64_t> messages_{0};
  std::thread thread_;
};

}  // namespace balancer
