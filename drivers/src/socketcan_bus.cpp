#include "balancer/drivers/socketcan_bus.hpp"

#include <fcntl.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <pthread.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include "balancer/drivers/nanoseconds.hpp"

namespace balancer {
namespace {

// A send or receive error that means the interface is down or gone, not a full queue.
bool link_error(int err) noexcept {
  return err == ENETDOWN || err == ENODEV || err == ENXIO || err == ENETUNREACH;
}

}  // namespace

int SocketCanBus::open_socket(const char** failed_step) const noexcept {
  const CanBusConfig& c = config_;
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    *failed_step = "socket(PF_CAN) (does this kernel have CAN? see scripts/with-vcan)";
    return -1;
  }
  const auto failed = [&](const char* step) {
    const int err = errno;
    ::close(fd);
    errno = err;
    *failed_step = step;
    return -1;
  };
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, c.interface.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) return failed("no such interface (ip link show)");
  const int ifindex = ifr.ifr_ifindex;
  if (::ioctl(fd, SIOCGIFFLAGS, &ifr) == 0 && !(ifr.ifr_flags & IFF_UP)) {
    errno = ENETDOWN;
    return failed("interface is down (ip link set IFACE up)");
  }
  const void* filters = c.filters.empty() ? nullptr : c.filters.data();
  const auto filter_bytes = static_cast<socklen_t>(c.filters.size() * sizeof(can_filter));
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters, filter_bytes) < 0)
    return failed("CAN_RAW_FILTER");
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &c.error_mask, sizeof c.error_mask) < 0)
    return failed("CAN_RAW_ERR_FILTER");
  const int one = 1;
  if (::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &c.receive_buffer_bytes, sizeof(int)) < 0)
    return failed("SO_RCVBUF");
  if (::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0)
    return failed("SO_TIMESTAMPNS");
  if (::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0) return failed("SO_RXQ_OVFL");
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifindex;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) return failed("bind");
  return fd;
}

SocketCanBus::SocketCanBus(const CanBusConfig& c) : config_(c), load_(c.bitrate_bps) {
  if (c.interface.empty() || c.interface.size() >= IFNAMSIZ) {
    throw std::runtime_error("CAN interface name '" + c.interface + "' is empty or too long");
  }
  std::snprintf(sysfs_flags_.data(), sysfs_flags_.size(), "/sys/class/net/%s/flags",
                c.interface.c_str());
  const char* step = "";
  fd_ = open_socket(&step);
  sysfs_ = fd_ >= 0 && ::access(sysfs_flags_.data(), R_OK) == 0;
  if (fd_ < 0) {
    std::string what = step;
    if (const auto at = what.find("IFACE"); at != std::string::npos)
      what.replace(at, 5, c.interface);
    throw std::runtime_error("CAN " + c.interface + ": " + what + ": " + std::strerror(errno));
  }
  for (std::size_t i = 0; i < kMaxBatch; ++i) {
    iov_[i] = {&frames_[i], sizeof(can_frame)};
    msgs_[i].msg_hdr.msg_iov = &iov_[i];
    msgs_[i].msg_hdr.msg_iovlen = 1;
  }
  try {
    reopener_ = std::thread([this] { reopen_while_lost(); });
  } catch (...) {
    ::close(fd_);
    throw;
  }
  pthread_setname_np(reopener_.native_handle(), c.reopen_thread_name.substr(0, 15).c_str());
}

void SocketCanBus::link_lost() noexcept {
  if (!link_up_) return;
  link_up_ = false;
  ++counters_.link_downs;
  link_.store(Link::kLost);  // no wake-up call from the loop: the thread looks every 100 ms
}

bool SocketCanBus::interface_up() const noexcept {
  if (!sysfs_) return true;  // no sysfs (a container without it): a new socket tells
  const int f = ::open(sysfs_flags_.data(), O_RDONLY | O_CLOEXEC);
  if (f < 0) return false;  // not there
  char text[32] = {};
  const ssize_t n = ::read(f, text, sizeof text - 1);
  ::close(f);
  if (n <= 0) return false;
  return (std::strtoul(text, nullptr, 16) & IFF_UP) != 0;  // "0x1003": hexadecimal flags
}

void SocketCanBus::reopen_while_lost() {
  std::unique_lock lock(wake_mutex_);
  while (!wake_.wait_for(lock, kReopenEvery, [this] { return stopping_; })) {
    // The old socket's last reference goes here, once the loop has taken the new one, so that
    // its release (which takes the rtnl lock) never falls to a receive or send still in it.
    if (retired_fd_ >= 0 && link_.load() == Link::kUp) {
      ::close(retired_fd_);
      retired_fd_ = -1;
    }
    if (link_.load() == Link::kLost && try_reopen()) link_.store(Link::kReopened);
  }
}

bool SocketCanBus::try_reopen() noexcept {
  ++reopen_attempts_;
  if (!interface_up()) return false;
  const char* step = "";
  const int fd = open_socket(&step);
  if (fd < 0) return false;                          // still down or gone: the next try in 100 ms
  const int old = ::fcntl(fd_, F_DUPFD_CLOEXEC, 0);  // no child of ours may hold it instead
  // In the old socket's place: whoever holds the descriptor now holds the new socket.
  if (old < 0 || ::dup3(fd, fd_, O_CLOEXEC) < 0) {
    if (old >= 0) ::close(old);
    ::close(fd);
    return false;
  }
  ::close(fd);
  if (retired_fd_ >= 0) ::close(retired_fd_);
  retired_fd_ = old;
  ++reopens_;
  return true;
}

SocketCanBus::~SocketCanBus() {
  {
    const std::lock_guard lock(wake_mutex_);
    stopping_ = true;
  }
  wake_.notify_one();
  if (reopener_.joinable()) reopener_.join();
  if (retired_fd_ >= 0) ::close(retired_fd_);
  if (fd_ >= 0) ::close(fd_);
}

std::size_t SocketCanBus::receive(std::span<RxFrame> out) noexcept {
  const std::size_t want = out.size() < kMaxBatch ? out.size() : kMaxBatch;
  std::size_t delivered = 0;
  // The kernel stamps on CLOCK_REALTIME; ages are taken on CLOCK_MONOTONIC (see the header).
  const std::int64_t realtime_ns = clock_ns(CLOCK_REALTIME);
  const std::int64_t mono_ns = clock_ns(CLOCK_MONOTONIC);
  if (!link_up_) {
    const bool reopened = link_.load() == Link::kReopened;  // first: its counts are in too
    counters_.reopen_attempts = reopen_attempts_.load();
    counters_.reopens = reopens_.load();
    if (!reopened) return 0;
    link_up_ = true;
    link_.store(Link::kUp);
    // A controller brought down and up again is error-active: a bus-off before is over (no
    // RESTARTED error frame says so when the restart is an ip link down/up).
    errors_.level = CanErrorState::Level::kActive;
    last_drop_count_ = 0;  // a new socket counts its drops from zero
    drained_ns_ = mono_ns;
  }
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
      if (link_error(errno)) link_lost();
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
    if (link_error(errno)) link_lost();
    ++counters_.tx_errors;
  }
  return false;
}

}  // namespace balancer
