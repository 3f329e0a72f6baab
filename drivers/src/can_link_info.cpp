#include "balancer/drivers/can_link_info.hpp"

#include <linux/can/netlink.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <net/if.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace balancer {
namespace {

using Bytes = std::span<const std::uint8_t>;

[[noreturn]] void malformed(const std::string& what) {
  throw std::runtime_error("malformed RTM_NEWLINK message: " + what);
}

// The payload of the first attribute of `type` in `attributes`, walked as the kernel's nla_ok()
// does: every attribute is checked, not only up to the one asked for, so that a message is
// either whole or refused. Fewer bytes left than an attribute header are padding. Read by copy:
// the bytes may lie at any alignment.
std::optional<Bytes> find_attribute(Bytes attributes, unsigned short type, const char* where) {
  std::optional<Bytes> found;
  std::size_t at = 0;
  while (attributes.size() - at >= sizeof(rtattr)) {
    rtattr a;
    std::memcpy(&a, attributes.data() + at, sizeof a);
    const std::size_t left = attributes.size() - at;
    if (a.rta_len < sizeof a || a.rta_len > left) {
      malformed(std::string("an attribute in ") + where + " says it has " +
                std::to_string(a.rta_len) + " bytes, " + std::to_string(left) + " are left");
    }
    // Some kernels flag nested attributes (NLA_F_NESTED): the type is in the other bits.
    if (!found && (a.rta_type & NLA_TYPE_MASK) == type)
      found = attributes.subspan(at + RTA_LENGTH(0), a.rta_len - RTA_LENGTH(0));
    at += std::min<std::size_t>(RTA_ALIGN(a.rta_len), left);
  }
  return found;
}

bool is_virtual(const std::string& kind) {
  return kind == "vcan" || kind == "vxcan";
}

// "1000000", not "1e+06": the number as an operator types it into a .network file.
std::string bit_per_s(double bps) {
  std::array<char, 32> text{};
  std::snprintf(text.data(), text.size(), "%.15g", bps);
  return text.data();
}

std::string how_to_set(const std::string& interface, double configured_bps) {
  const std::string ip = "ip link set " + interface;
  return "systemd-networkd: BitRate= in the [CAN] section of the .network file; by hand: " + ip +
         " down; " + ip + " type can bitrate " + bit_per_s(configured_bps) + "; " + ip + " up";
}

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  [[nodiscard]] int get() const { return fd_; }

 private:
  int fd_;
};

}  // namespace

CanLinkInfo parse_can_link_info(Bytes message) {
  nlmsghdr h;
  if (message.size() < sizeof h) {
    malformed(std::to_string(message.size()) + " bytes, shorter than a netlink header (" +
              std::to_string(sizeof h) + ")");
  }
  std::memcpy(&h, message.data(), sizeof h);
  if (h.nlmsg_len < sizeof h || h.nlmsg_len > message.size()) {
    malformed("its header says " + std::to_string(h.nlmsg_len) + " bytes, " +
              std::to_string(message.size()) + " arrived (truncated?)");
  }
  if (h.nlmsg_type != RTM_NEWLINK) {
    malformed("netlink message type " + std::to_string(h.nlmsg_type) + ", not RTM_NEWLINK (" +
              std::to_string(RTM_NEWLINK) + ")");
  }
  // IFLA_RTA(): the attributes follow the ifinfomsg, padded to NLMSG_ALIGNTO.
  constexpr std::size_t kAttributesAt = NLMSG_HDRLEN + NLMSG_ALIGN(sizeof(ifinfomsg));
  if (h.nlmsg_len < kAttributesAt) {
    malformed(std::to_string(h.nlmsg_len) + " bytes, too short for its ifinfomsg (" +
              std::to_string(kAttributesAt) + ")");
  }
  const Bytes attributes = message.subspan(kAttributesAt, h.nlmsg_len - kAttributesAt);
  CanLinkInfo info;
  const std::optional<Bytes> link_info = find_attribute(attributes, IFLA_LINKINFO, "the link");
  if (!link_info) return info;  // no rtnl_link_ops: loopback, a physical Ethernet port
  if (const auto kind = find_attribute(*link_info, IFLA_INFO_KIND, "IFLA_LINKINFO")) {
    // NUL-terminated by the kernel; the NUL is not part of the name.
    const auto end = std::find(kind->begin(), kind->end(), std::uint8_t{0});
    info.kind.assign(kind->begin(), end);
  }
  const std::optional<Bytes> data = find_attribute(*link_info, IFLA_INFO_DATA, "IFLA_LINKINFO");
  if (info.kind != "can" || !data) return info;
  // The kernel leaves IFLA_CAN_BITTIMING out while no bitrate is set (can_fill_info()).
  const std::optional<Bytes> timing = find_attribute(*data, IFLA_CAN_BITTIMING, "IFLA_INFO_DATA");
  if (!timing) return info;
  can_bittiming bt;
  if (timing->size() < sizeof bt) {
    malformed("IFLA_CAN_BITTIMING has " + std::to_string(timing->size()) +
              " bytes, struct can_bittiming " + std::to_string(sizeof bt));
  }
  std::memcpy(&bt, timing->data(), sizeof bt);
  if (bt.bitrate != 0) info.bitrate_bps = bt.bitrate;
  return info;
}

CanLinkInfo read_can_link_info(const std::string& interface) {
  if (interface.empty() || interface.size() >= IFNAMSIZ) {
    throw std::runtime_error("CAN interface name '" + interface + "' is empty or too long");
  }
  const auto fail = [&](const std::string& step) {
    throw std::runtime_error("CAN " + interface + ": " + step + ": " + std::strerror(errno));
  };
  const Fd fd(::socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_ROUTE));
  if (fd.get() < 0) fail("socket(NETLINK_ROUTE)");
  // The kernel answers a get at once; the bound only keeps a wedged start from hanging.
  const timeval timeout{1, 0};
  if (::setsockopt(fd.get(), SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout) < 0)
    fail("SO_RCVTIMEO");

  // RTM_GETLINK by name (ifi_index 0). Unlike SIOCGIFINDEX, a name that does not exist does not
  // make the kernel try to load a module for it: the answer is ENODEV at once.
  constexpr std::size_t kNameAt = NLMSG_SPACE(sizeof(ifinfomsg));
  std::array<std::uint8_t, kNameAt + RTA_SPACE(IFNAMSIZ)> request{};
  const rtattr name{static_cast<unsigned short>(RTA_LENGTH(interface.size() + 1)), IFLA_IFNAME};
  const nlmsghdr h{static_cast<std::uint32_t>(kNameAt + RTA_SPACE(interface.size() + 1)),
                   RTM_GETLINK, NLM_F_REQUEST, 1, 0};
  ifinfomsg link{};
  link.ifi_family = AF_UNSPEC;
  std::memcpy(request.data(), &h, sizeof h);
  std::memcpy(request.data() + NLMSG_HDRLEN, &link, sizeof link);
  std::memcpy(request.data() + kNameAt, &name, sizeof name);
  std::memcpy(request.data() + kNameAt + RTA_LENGTH(0), interface.c_str(), interface.size() + 1);
  sockaddr_nl kernel{};
  kernel.nl_family = AF_NETLINK;
  if (::sendto(fd.get(), request.data(), h.nlmsg_len, 0, reinterpret_cast<sockaddr*>(&kernel),
               sizeof kernel) < 0)
    fail("send RTM_GETLINK");

  // One link's message is a few kilobytes (iproute2 reads into 32 KiB too).
  std::vector<std::uint8_t> reply(32768);
  for (;;) {
    sockaddr_nl from{};
    socklen_t from_len = sizeof from;
    // MSG_TRUNC: the datagram's whole length, so that a cut reply is seen as one.
    const ssize_t n = ::recvfrom(fd.get(), reply.data(), reply.size(), MSG_TRUNC,
                                 reinterpret_cast<sockaddr*>(&from), &from_len);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      throw std::runtime_error("CAN " + interface + ": no answer to RTM_GETLINK within 1 s");
    }
    if (n < 0) fail("receive RTM_GETLINK's answer");
    if (static_cast<std::size_t>(n) > reply.size()) {
      throw std::runtime_error("CAN " + interface + ": the link's RTM_NEWLINK has " +
                               std::to_string(n) + " bytes, more than the " +
                               std::to_string(reply.size()) + " read");
    }
    const Bytes got(reply.data(), static_cast<std::size_t>(n));
    nlmsghdr r;
    if (from.nl_pid != 0 || got.size() < sizeof r) continue;  // not the kernel's answer
    std::memcpy(&r, got.data(), sizeof r);
    if (r.nlmsg_seq != h.nlmsg_seq) continue;
    if (r.nlmsg_type != NLMSG_ERROR) {
      try {
        return parse_can_link_info(got);
      } catch (const std::runtime_error& e) {
        throw std::runtime_error("CAN " + interface + ": " + e.what());
      }
    }
    nlmsgerr e;
    if (got.size() < NLMSG_HDRLEN + sizeof e.error) {
      throw std::runtime_error("CAN " + interface + ": a cut NLMSG_ERROR to RTM_GETLINK");
    }
    std::memcpy(&e.error, got.data() + NLMSG_HDRLEN, sizeof e.error);
    if (e.error == -ENODEV) {
      throw std::runtime_error("CAN interface " + interface + " does not exist (ip link show " +
                               interface + ")");
    }
    if (e.error == 0) throw std::runtime_error("CAN " + interface + ": RTM_GETLINK got no link");
    errno = -e.error;
    fail("RTM_GETLINK");
  }
}

std::optional<std::string> can_bitrate_problem(const std::string& interface,
                                               const CanLinkInfo& link, double configured_bps) {
  if (link.kind != "can") return std::nullopt;  // nothing here has a bitrate to compare
  const std::string configured = bit_per_s(configured_bps);
  if (!link.bitrate_bps) {
    return interface +
           " has no bitrate (its bit timing is not set) but devices.can_bitrate_bps is " +
           configured + ": set it (" + how_to_set(interface, configured_bps) + ")";
  }
  if (static_cast<double>(*link.bitrate_bps) == configured_bps) return std::nullopt;
  return interface + " runs at " + std::to_string(*link.bitrate_bps) +
         " bit/s but devices.can_bitrate_bps is " + configured + ": set one to the other (" +
         how_to_set(interface, configured_bps) + ")";
}

std::string can_link_summary(const std::string& interface, const CanLinkInfo& link) {
  const std::string head = "CAN " + interface + ": ";
  if (is_virtual(link.kind)) return head + "virtual (" + link.kind + "), no bitrate to check";
  if (link.kind == "can" && link.bitrate_bps)
    return head + "kind can, " + std::to_string(*link.bitrate_bps) + " bit/s as configured";
  // Not a CAN link at all: the CAN socket's bind says so next.
  return head + (link.kind.empty() ? "no link kind" : "kind " + link.kind) +
         ", no bitrate to check";
}

}  // namespace balancer
