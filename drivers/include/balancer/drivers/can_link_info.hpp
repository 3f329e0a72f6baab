#pragma once
// What the kernel says about a CAN interface over rtnetlink (what `ip -details link show can0`
// prints): its kind and, for a CAN controller, its bitrate. balancerd reads it at start and
// refuses a bus that runs at another bitrate than its configuration says: the VESCs and the IMU
// would not be heard, and the bus-load account would be wrong.

#include <cstdint>
#include <optional>
#include <span>
#include <string>

namespace balancer {

struct CanLinkInfo {
  std::string kind;  ///< IFLA_INFO_KIND: "can", "vcan", "vxcan", ...; "" without IFLA_LINKINFO
  /// IFLA_CAN_BITTIMING's bitrate, only for kind "can" and only once bit timing is set.
  std::optional<std::uint32_t> bitrate_bps;
};

/// Pure: the link info in the bytes of one RTM_NEWLINK message (nlmsghdr, ifinfomsg, attributes).
/// Throws std::runtime_error naming what is wrong if a length does not fit (a truncated or
/// malformed message); never reads outside `message`.
CanLinkInfo parse_can_link_info(std::span<const std::uint8_t> message);

/// Set-up, not realtime: asks the kernel (RTM_GETLINK by name, NETLINK_ROUTE, 1 s timeout).
/// Throws std::runtime_error if the interface does not exist (naming it) or netlink fails.
CanLinkInfo read_can_link_info(const std::string& interface);

/// Pure: why the link does not fit the configuration (a bitrate other than configured_bps, or a
/// CAN controller whose bit timing is not set), as a message that says what to fix; nullopt when
/// it fits, or when there is no bitrate to check (vcan, vxcan, any other kind).
std::optional<std::string> can_bitrate_problem(const std::string& interface,
                                               const CanLinkInfo& link, double configured_bps);

/// Pure: one line for the log on a link can_bitrate_problem found fine, e.g. "CAN can0: kind can,
/// 1000000 bit/s as configured" or "CAN vcan0: virtual (vcan), no bitrate to check".
std::string can_link_summary(const std::string& interface, const CanLinkInfo& link);

}  // namespace balancer
