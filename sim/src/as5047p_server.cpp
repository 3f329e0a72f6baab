#include "balancer/sim/as5047p_server.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "balancer/drivers/as5047p.hpp"

namespace balancer {

std::uint16_t As5047pModel::exchange(std::uint16_t command, std::uint16_t angle_counts) noexcept {
  const std::uint16_t reply = pending_;
  if (!as5047p::parity_ok(command)) {
    error_ = true;  // PARERR, reported through EF until ERRFL is read
    ++parity_errors_;
    pending_ = as5047p::data_reply(0, true);
    return reply;
  }
  const std::uint16_t address = command & 0x3FFF;
  if (address == as5047p::kErrfl) {
    pending_ = as5047p::data_reply(error_ ? 0x4 : 0x0, false);
    error_ = false;
  } else if (address == as5047p::kAngleCom || address == 0x3FFE) {
    pending_ = as5047p::data_reply(angle_counts, error_);
  } else if (address == as5047p::kDiaagc) {
    pending_ = as5047p::data_reply(as5047p::kDiaagcLf | 0x40, error_);  // LF ready, mid AGC
  } else {
    pending_ = as5047p::data_reply(0, error_);
  }
  return reply;
}

std::uint16_t on_line(std::uint16_t reply, EncoderLine line) noexcept {
  switch (line) {
    case EncoderLine::kHealthy:
      return reply;
    case EncoderLine::kParity:
      return static_cast<std::uint16_t>(reply ^ 0x8000);
    case EncoderLine::kErrorFlag:
      return as5047p::with_parity(static_cast<std::uint16_t>(reply | 0x4000));
    case EncoderLine::kStuckLow:
      return 0x0000;
    case EncoderLine::kStuckHigh:
      return 0xFFFF;
  }
  return reply;
}

As5047pServer::As5047pServer(const std::string& path) : path_(path) {
  sockaddr_un addr{};
  if (path.size() >= sizeof addr.sun_path)
    throw std::runtime_error("SPI socket path too long: " + path);
  ::unlink(path.c_str());
  listen_fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size());
  if (listen_fd_ < 0 || ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0 ||
      ::listen(listen_fd_, 1) < 0) {
    throw std::runtime_error("SPI socket " + path + ": " + std::strerror(errno));
  }
  thread_ = std::thread([this] { serve(); });
  pthread_setname_np(thread_.native_handle(), "sim-encoder");
}

As5047pServer::~As5047pServer() {
  running_ = false;
  thread_.join();
  ::close(listen_fd_);
  ::unlink(path_.c_str());
}

void As5047pServer::serve() {
  while (running_) {
    pollfd p{listen_fd_, POLLIN, 0};
    if (::poll(&p, 1, 100) != 1) continue;
    const int client = ::accept(listen_fd_, nullptr, nullptr);
    if (client < 0) continue;
    As5047pModel chip;  // a new connection is a power-cycled chip
    while (running_) {
      pollfd c{client, POLLIN, 0};
      if (::poll(&c, 1, 100) != 1) continue;
      std::uint8_t in[2 * 8];
      const ssize_t n = ::recv(client, in, sizeof in, 0);
      if (n <= 0) break;  // client gone
      std::uint8_t out[2 * 8];
      const std::uint16_t counts = counts_.load(std::memory_order_relaxed);
      const EncoderLine line = line_.load(std::memory_order_relaxed);
      for (ssize_t i = 0; i + 1 < n; i += 2) {
        const auto r = on_line(
            chip.exchange(static_cast<std::uint16_t>((in[i] << 8) | in[i + 1]), counts), line);
        out[i] = static_cast<std::uint8_t>(r >> 8);
        out[i + 1] = static_cast<std::uint8_t>(r & 0xFF);
      }
      (void)::send(client, out, static_cast<std::size_t>(n), MSG_NOSIGNAL);
      ++messages_;
    }
    ::close(client);
  }
}

}  // namespace balancer
