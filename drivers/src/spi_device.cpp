#include "balancer/drivers/spi_device.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace balancer {
namespace {

[[noreturn]] void fail(const std::string& what) {
  throw std::runtime_error(what + ": " + std::strerror(errno));
}

}  // namespace

std::size_t build_spi_transfers(const SpidevConfig& c, std::span<const std::uint16_t> tx,
                                std::uint8_t* tx_bytes, std::uint8_t* rx_bytes,
                                spi_ioc_transfer* xfers) noexcept {
  for (std::size_t i = 0; i < tx.size(); ++i) {
    if (c.bits_per_word == 16) {
      std::memcpy(tx_bytes + 2 * i, &tx[i], 2);  // CPU byte order, the controller shifts MSB first
    } else {
      tx_bytes[2 * i] = static_cast<std::uint8_t>(tx[i] >> 8);  // MSB first on the wire
      tx_bytes[2 * i + 1] = static_cast<std::uint8_t>(tx[i] & 0xFF);
    }
    spi_ioc_transfer& x = xfers[i];
    std::memset(&x, 0, sizeof x);
    x.tx_buf = reinterpret_cast<std::uintptr_t>(tx_bytes + 2 * i);
    x.rx_buf = reinterpret_cast<std::uintptr_t>(rx_bytes + 2 * i);
    x.len = 2;
    x.speed_hz = c.speed_hz;
    x.bits_per_word = c.bits_per_word;
    const bool last = i + 1 == tx.size();
    x.cs_change = last ? 0 : 1;  // CS high between frames: the AS5047P acts on its rising edge
    x.delay_usecs = last ? 0 : c.cs_high_delay_us;
  }
  return tx.size();
}

void read_spi_words(const SpidevConfig& c, const std::uint8_t* rx_bytes,
                    std::span<std::uint16_t> rx) noexcept {
  for (std::size_t i = 0; i < rx.size(); ++i) {
    if (c.bits_per_word == 16) {
      std::memcpy(&rx[i], rx_bytes + 2 * i, 2);
    } else {
      rx[i] = static_cast<std::uint16_t>((rx_bytes[2 * i] << 8) | rx_bytes[2 * i + 1]);
    }
  }
}

LinuxSpidev::LinuxSpidev(const SpidevConfig& c) : c_(c) {
  if (c.bits_per_word != 8 && c.bits_per_word != 16) {
    throw std::runtime_error("spidev " + c.device + ": bits_per_word must be 8 or 16");
  }
  fd_ = ::open(c.device.c_str(), O_RDWR | O_CLOEXEC);
  if (fd_ < 0)
    fail("spidev " + c.device + ": open (is the spidev driver bound, and may we open it?)");
  std::uint8_t mode = c.mode;
  std::uint8_t bits = c.bits_per_word;
  std::uint32_t speed = c.speed_hz;
  if (::ioctl(fd_, SPI_IOC_WR_MODE, &mode) < 0) fail("spidev " + c.device + ": SPI_IOC_WR_MODE");
  if (::ioctl(fd_, SPI_IOC_WR_BITS_PER_WORD, &bits) < 0) {
    fail("spidev " + c.device + ": SPI_IOC_WR_BITS_PER_WORD (try bits_per_word 8)");
  }
  if (::ioctl(fd_, SPI_IOC_WR_MAX_SPEED_HZ, &speed) < 0)
    fail("spidev " + c.device + ": SPI_IOC_WR_MAX_SPEED_HZ");
}

LinuxSpidev::~LinuxSpidev() {
  if (fd_ >= 0) ::close(fd_);
}

bool LinuxSpidev::transfer(std::span<const std::uint16_t> tx,
                           std::span<std::uint16_t> rx) noexcept {
  if (tx.size() > kMaxFrames || rx.size() != tx.size()) return false;
  std::uint8_t tx_bytes[2 * kMaxFrames];
  std::uint8_t rx_bytes[2 * kMaxFrames];
  spi_ioc_transfer xfers[kMaxFrames];
  const std::size_t n = build_spi_transfers(c_, tx, tx_bytes, rx_bytes, xfers);
  if (::ioctl(fd_, SPI_IOC_MESSAGE(n), xfers) < 0) return false;
  read_spi_words(c_, rx_bytes, rx);
  return true;
}

SocketSpi::SocketSpi(const std::string& path, int reply_timeout_us)
    : timeout_us_(reply_timeout_us) {
  sockaddr_un addr{};
  if (path.size() >= sizeof addr.sun_path)
    throw std::runtime_error("SPI socket path too long: " + path);
  fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  if (fd_ < 0) fail("SPI socket");
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size());
  if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    ::close(fd_);
    fail("SPI socket " + path + ": connect (is balancer-sim running with --spi-socket " + path +
         "?)");
  }
}

SocketSpi::~SocketSpi() {
  if (fd_ >= 0) ::close(fd_);
}

bool SocketSpi::connected() const noexcept {
  pollfd p{fd_, 0, 0};
  return ::poll(&p, 1, 0) == 0 || (p.revents & (POLLHUP | POLLERR)) == 0;
}

bool SocketSpi::transfer(std::span<const std::uint16_t> tx, std::span<std::uint16_t> rx) noexcept {
  if (tx.size() > kMaxFrames || rx.size() != tx.size()) return false;
  std::uint8_t out[2 * kMaxFrames];
  for (std::size_t i = 0; i < tx.size(); ++i) {
    out[2 * i] = static_cast<std::uint8_t>(tx[i] >> 8);
    out[2 * i + 1] = static_cast<std::uint8_t>(tx[i] & 0xFF);
  }
  if (::send(fd_, out, 2 * tx.size(), MSG_DONTWAIT | MSG_NOSIGNAL) !=
      static_cast<ssize_t>(2 * tx.size())) {
    return false;
  }
  pollfd p{fd_, POLLIN, 0};
  // A bounded wait: the simulator answers within microseconds; a missing answer is a failed read.
  const int timeout_ms = timeout_us_ < 0 ? -1 : (timeout_us_ + 999) / 1000;
  if (::poll(&p, 1, timeout_ms) != 1) return false;
  std::uint8_t in[2 * kMaxFrames];
  if (::recv(fd_, in, sizeof in, MSG_DONTWAIT) != static_cast<ssize_t>(2 * tx.size())) return false;
  for (std::size_t i = 0; i < rx.size(); ++i)
    rx[i] = static_cast<std::uint16_t>((in[2 * i] << 8) | in[2 * i + 1]);
  return true;
}

}  // namespace balancer
