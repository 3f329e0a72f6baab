#pragma once
// A SPI device as the encoder driver sees it: messages of 16-bit frames, chip select released
// between frames. Two siblings: Linux spidev (the robot) and a Unix-domain socket to
// balancer-sim (tests; Linux has no virtual spidev).

#include <linux/spi/spidev.h>

#include <cstdint>
#include <span>
#include <string>

namespace balancer {

class SpiDevice {
 public:
  virtual ~SpiDevice() = default;
  /// Realtime: one message; rx[i] is what came back while tx[i] went out. At most kMaxFrames.
  /// Returns false (and the caller counts it) if the message could not be carried out.
  virtual bool transfer(std::span<const std::uint16_t> tx,
                        std::span<std::uint16_t> rx) noexcept = 0;
  static constexpr std::size_t kMaxFrames = 8;
};

struct SpidevConfig {
  std::string device = "/dev/spidev0.0";
  std::uint8_t mode = SPI_MODE_1;      ///< AS5047P: CPOL 0, CPHA 1
  std::uint32_t speed_hz = 4000000;    ///< <= 10 MHz for the AS5047P
  std::uint8_t bits_per_word = 8;      ///< 8 (portable, MSB byte first) or 16 (CPU byte order)
  std::uint16_t cs_high_delay_us = 1;  ///< delay before CS goes high between frames (>= 350 ns)
};

/// Fill one spi_ioc_transfer per frame (cs_change = 1 on all but the last) and the byte buffers
/// they point at. Pure: the spidev path's frame format, unit-tested without hardware.
/// Returns the number of transfers (tx.size()); tx.size() must be <= kMaxFrames.
std::size_t build_spi_transfers(const SpidevConfig& c, std::span<const std::uint16_t> tx,
                                std::uint8_t* tx_bytes, std::uint8_t* rx_bytes,
                                spi_ioc_transfer* xfers) noexcept;
/// The 16-bit words back out of the receive bytes, in the same format.
void read_spi_words(const SpidevConfig& c, const std::uint8_t* rx_bytes,
                    std::span<std::uint16_t> rx) noexcept;

class LinuxSpidev final : public SpiDevice {
 public:
  /// Set-up: opens the node and sets mode, bits per word and speed; throws std::runtime_error
  /// naming the device and the ioctl that failed.
  explicit LinuxSpidev(const SpidevConfig& c);
  ~LinuxSpidev() override;
  LinuxSpidev(const LinuxSpidev&) = delete;
  LinuxSpidev& operator=(const LinuxSpidev&) = delete;
  bool transfer(std::span<const std::uint16_t> tx, std::span<std::uint16_t> rx) noexcept override;

 private:
  SpidevConfig c_;
  int fd_ = -1;
};

/// The simulator sibling: each message is one SOCK_SEQPACKET datagram of big-endian 16-bit
/// words to balancer-sim, answered by one datagram of the same length.
class SocketSpi final : public SpiDevice {
 public:
  /// Set-up: connects to the socket path; throws std::runtime_error naming it. A reply not there
  /// within reply_timeout_us is a failed transfer; a negative timeout waits for it (a lockstep
  /// run, whose time is simulated: only a closed socket or a signal ends the wait).
  SocketSpi(const std::string& path, int reply_timeout_us);
  ~SocketSpi() override;
  SocketSpi(const SocketSpi&) = delete;
  SocketSpi& operator=(const SocketSpi&) = delete;
  bool transfer(std::span<const std::uint16_t> tx, std::span<std::uint16_t> rx) noexcept override;
  /// Realtime, non-blocking: false once the simulator has closed its end (it exited).
  [[nodiscard]] bool connected() const noexcept;

 private:
  int fd_ = -1;
  int timeout_us_;
};

}  // namespace balancer
