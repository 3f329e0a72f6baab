#include "balancer/drivers/socketcan_bus.hpp"

#include <fcntl.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include "balancer/drivers/nanoseconds.hpp"

namespace balancer {
namespace {

[[noreturn]] void fail(const std::string& iface, const std::string& what) {
  throw std::runtime_error("CAN " + iface + ": " + what + ": " + std::strerror(errno));
}

}  // namespace

SocketCanBus::SocketCanBus(const CanBusConfig& c) : interface_(c.interface), load_(c.bitrate_bps) {
  if (c.interface.empty() || c.interface.size() >= IFNAMSIZ) {
    throw std::runtime_error("CAN interface name '" + c.interface + "' is empty or too long");
  }
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0)
    fail(c.interface, "socket(PF_CAN) (does this kernel have CAN? see scripts/with-vcan)");
  try {
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, c.interface.c_str(), IFNAMSIZ - 1);
    if (::ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) fail(c.interface, "no such interface (ip link show)");
    const int ifindex = ifr.ifr_ifindex;
    if (::ioctl(fd_, SIOCGIFFLAGS, &ifr) == 0 && !(ifr.ifr_flags & IFF_UP)) {
      errno = ENETDOWN;
      fail(c.interface, "interface is down (ip link set " + c.interface + " up)");
    }
    const void* filters = c.filters.empty() ? nullptr : c.filters.data();
    const auto filter_bytes = static_cast<socklen_t>(c.filters.size() * sizeof(can_filter));
    if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, filters, filter_bytes) < 0)
      fail(c.interface, "CAN_RAW_FILTER");
    if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &c.error_mask, sizeof c.error_mask) <
        0) {
      fail(c.interface, "CAN_RAW_ERR_FILTER");
    }
    const int one = 1;
    if (::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &c.receive_buffer_bytes, sizeof(int)) < 0)
      fail(c.interface, "SO_RCVBUF");
    if (::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0)
      fail(c.interface, "SO_TIMESTAMPNS");
    if (::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0)
      fail(c.interface, "SO_RXQ_OVFL");
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifindex;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) fail(c.interface, "bind");
  } catch (...) {
    ::close(fd_);
    throw;
  }
  for (std::size_t i = 0; i < kMaxBatch; ++i) {
    iov_[i] = {&frames_[i], sizeof(can_frame)};
    msgs_[i].msg_hdr.msg_iov = &iov_[i];
    msgs_[i].msg_hdr.msg_iovlen = 1;
  }
}

SocketCanBus::~SocketCanBus() {
  if (fd_ >= 0) ::close(fd_);
}

std::size_t SocketCanBus::receive(std::span<RxFrame> out) noexcept {
  const std::size_t want = out.size() < kMaxBatch ? out.size() : kMaxBatch;
  std::size_t delivered = 0;
  // The kernel stamps on CLOCK_REALTIME; ages are taken on CLOCK_MONOTONIC (see the header).
  const std::int64_t realtime_ns = clock_ns(CLOCK_REALTIME);
  const std::int64_t mono_ns = clock_ns(CLOCK_MONOTONIC);
  const std::int64_t earliest_ns = drained_ns_;
  const auto on_monotonic = [&](std::int64_t kernel_ns) {
    if (kernel_ns == 0) return mono_ns;
    return std::clamp(kernel_ns - realtime_ns + mono_ns, earliest_ns, mono_ns);
  };
  while (delivered < want) {
    const std::size_t batch = want - delivered;
    for (std::size_t i = 0; i < batch; ++i) {
      msgs_[i].msg_hdr.msg_control = control_[i].data();
      msgs_[i].msg_hdr.msg_controllen = kControlBytes;
      msgs_[i].msg_hdr.msg_flags = 0;
    }
    const int n =
        ::recvmmsg(fd_, msgs_.data(), static_cast<unsigned>(batch), MSG_DONTWAIT, nullptr);
    if (n < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) ++counters_.rx_errors;
      if (errno == EAGAIN || errno == EWOULDBLOCK) drained_ns_ = mono_ns;
      break;
    }
    for (int i = 0; i < n; ++i) {
      if (msgs_[i].msg_len < sizeof(can_frame)) {
        ++counters_.rx_short;
        continue;
      }
      std::int64_t stamp_ns = 0;
      for (cmsghdr* cm = CMSG_FIRSTHDR(&msgs_[i].msg_hdr); cm != nullptr;
           cm = CMSG_NXTHDR(&msgs_[i].msg_hdr, cm)) {
        if (cm->cmsg_level != SOL_SOCKET) continue;
        if (cm->cmsg_type == SO_TIMESTAMPNS) {
          timespec ts;
          std::memcpy(&ts, CMSG_DATA(cm), sizeof ts);
          stamp_ns = ts.tv_sec * 1000000000LL + ts.tv_nsec;
        } else if (cm->cmsg_type == SO_RXQ_OVFL) {
          std::uint32_t drops;
          std::memcpy(&drops, CMSG_DATA(cm), sizeof drops);
          // Cumulative, wraps like the kernel's.
          (drops_before_start_pending_ ? counters_.kernel_drops_at_start
                                       : counters_.kernel_drops) += drops - last_drop_count_;
          last_drop_count_ = drops;
        }
      }
      drops_before_start_pending_ = false;
      const can_frame& f = frames_[static_cast<std::size_t>(i)];
      if (f.can_id & CAN_ERR_FLAG) {
        decode_error_frame(f, errors_);
        continue;
      }
      ++counters_.rx_frames;
      load_.add(f);
      out[delivered++] = {f, on_monotonic(stamp_ns)};
    }
    if (static_cast<std::size_t>(n) < batch) {  // the queue is empty
      drained_ns_ = mono_ns;
      break;
    }
  }
  return delivered;
}

std::uint64_t SocketCanBus::discard_queued() noexcept {
  std::array<RxFrame, kMaxBatch> sink;
  const std::uint64_t before = counters_.rx_frames;
  while (receive(sink) == sink.size()) {
  }
  const std::uint64_t n = counters_.rx_frames - before;
  counters_.discarded_at_start += n;
  counters_.rx_frames = before;
  counters_.kernel_drops_at_start += counters_.kernel_drops;
  counters_.kernel_drops = 0;
  // A frame carries the drop count as it was when it was queued: the drops after the queue
  // filled show with the first frame queued after this drain. The queue is empty now, so
  // whatever that frame adds happened during start-up.
  drops_before_start_pending_ = true;
  load_ = BusLoadMeter(load_.bitrate_bps());
  return n;
}

std::int64_t SocketCanBus::now_ns() const noexcept {
  return clock_ns(CLOCK_MONOTONIC);
}

bool SocketCanBus::send(const can_frame& f) noexcept {
  const ssize_t n = ::send(fd_, &f, sizeof f, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(sizeof f)) {
    ++counters_.tx_frames;
    load_.add(f);
    return true;
  }
  if (n < 0 && errno == ENOBUFS) {
    ++counters_.tx_enobufs;
  } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
    ++counters_.tx_eagain;
  } else {
    ++counters_.tx_errors;
  }
  return false;
}

}  // namespace balancer
