// The CAN link's kind and bitrate as balancerd reads them at start. The messages are laid out
// here with the kernel's own headers and macros (NLMSG_*, RTA_*, struct can_bittiming), as
// rtnetlink sends them, not with the code under test.
#include <gtest/gtest.h>
#include <linux/can/netlink.h>
#include <linux/if_link.h>
#include <linux/netlink.h>
#include <linux/rtnetlink.h>
#include <sys/socket.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "balancer/drivers/can_link_info.hpp"

namespace balancer {
namespace {

// An RTM_NEWLINK message: nlmsghdr, ifinfomsg, then attributes, nests closed by hand.
class LinkMessage {
 public:
  LinkMessage() : bytes_(NLMSG_SPACE(sizeof(ifinfomsg))) {}
  void put(unsigned short type, const void* payload, std::size_t n) {
    const std::size_t at = bytes_.size();
    bytes_.resize(at + RTA_SPACE(n));
    const rtattr a{static_cast<unsigned short>(RTA_LENGTH(n)), type};
    std::memcpy(bytes_.data() + at, &a, sizeof a);
    if (n > 0) std::memcpy(bytes_.data() + at + RTA_LENGTH(0), payload, n);
  }
  void put_string(unsigned short type, const std::string& s) { put(type, s.c_str(), s.size() + 1); }
  std::size_t open(unsigned short type) {
    const std::size_t at = bytes_.size();
    put(type, nullptr, 0);
    return at;
  }
  void close(std::size_t at) {
    rtattr a;
    std::memcpy(&a, bytes_.data() + at, sizeof a);
    a.rta_len = static_cast<unsigned short>(bytes_.size() - at);
    std::memcpy(bytes_.data() + at, &a, sizeof a);
  }
  [[nodiscard]] std::vector<std::uint8_t> bytes() const {
    std::vector<std::uint8_t> m = bytes_;
    const nlmsghdr h{static_cast<std::uint32_t>(m.size()), RTM_NEWLINK, 0, 1, 0};
    ifinfomsg link{};
    link.ifi_family = AF_UNSPEC;
    link.ifi_index = 7;
    std::memcpy(m.data(), &h, sizeof h);
    std::memcpy(m.data() + NLMSG_LENGTH(0), &link, sizeof link);
    return m;
  }

 private:
  std::vector<std::uint8_t> bytes_;
};

// What a CAN controller's RTM_NEWLINK holds around the bit timing (can_fill_info()): the name
// and MTU before IFLA_LINKINFO, the state and clock beside IFLA_CAN_BITTIMING.
std::vector<std::uint8_t> can_link(std::uint32_t bitrate_bps, bool with_bit_timing = true,
                                   unsigned short nest_flags = 0) {
  LinkMessage m;
  m.put_string(IFLA_IFNAME, "can0");
  const std::uint32_t mtu = 16;
  m.put(IFLA_MTU, &mtu, sizeof mtu);
  const std::size_t info = m.open(IFLA_LINKINFO | nest_flags);
  m.put_string(IFLA_INFO_KIND, "can");
  const std::size_t data = m.open(IFLA_INFO_DATA | nest_flags);
  const std::uint32_t state = CAN_STATE_ERROR_ACTIVE;
  m.put(IFLA_CAN_STATE, &state, sizeof state);
  if (with_bit_timing) {
    can_bittiming bt{};
    bt.bitrate = bitrate_bps;
    bt.sample_point = 875;
    m.put(IFLA_CAN_BITTIMING, &bt, sizeof bt);
  }
  const can_clock clock{80000000};
  m.put(IFLA_CAN_CLOCK, &clock, sizeof clock);
  m.close(data);
  m.close(info);
  const std::uint32_t txqlen = 10;
  m.put(IFLA_TXQLEN, &txqlen, sizeof txqlen);
  return m.bytes();
}

std::vector<std::uint8_t> virtual_link(const std::string& kind) {
  LinkMessage m;
  m.put_string(IFLA_IFNAME, kind + "0");
  const std::size_t info = m.open(IFLA_LINKINFO);
  m.put_string(IFLA_INFO_KIND, kind);
  m.close(info);
  return m.bytes();
}

// Where IFLA_CAN_BITTIMING's rtattr lies in can_link(): found by its type and length.
std::size_t bit_timing_attribute(const std::vector<std::uint8_t>& m) {
  for (std::size_t at = 0; at + RTA_LENGTH(sizeof(can_bittiming)) <= m.size(); at += RTA_ALIGNTO) {
    rtattr a;
    std::memcpy(&a, m.data() + at, sizeof a);
    if (a.rta_type == IFLA_CAN_BITTIMING && a.rta_len == RTA_LENGTH(sizeof(can_bittiming)))
      return at;
  }
  ADD_FAILURE() << "no IFLA_CAN_BITTIMING";
  return 0;
}

std::string problem(const CanLinkInfo& link, double configured_bps,
                    const std::string& interface = "can0") {
  return can_bitrate_problem(interface, link, configured_bps).value_or("");
}

TEST(CanLinkInfo, ACanLinkWithBitTimingParsesToItsBitrate) {
  const CanLinkInfo info = parse_can_link_info(can_link(500000));
  EXPECT_EQ(info.kind, "can");
  ASSERT_TRUE(info.bitrate_bps.has_value());
  EXPECT_EQ(*info.bitrate_bps, 500000u);
}

TEST(CanLinkInfo, NestsFlaggedNestedParseTheSame) {
  const CanLinkInfo info = parse_can_link_info(can_link(1000000, true, NLA_F_NESTED));
  EXPECT_EQ(info.kind, "can");
  EXPECT_EQ(info.bitrate_bps, std::optional<std::uint32_t>(1000000));
}

TEST(CanLinkInfo, VcanParsesToItsKindWithoutBitrate) {
  for (const std::string kind : {"vcan", "vxcan"}) {
    const CanLinkInfo info = parse_can_link_info(virtual_link(kind));
    EXPECT_EQ(info.kind, kind);
    EXPECT_FALSE(info.bitrate_bps.has_value()) << kind;
  }
}

TEST(CanLinkInfo, ACanLinkWithoutBitTimingHasNoBitrate) {
  const CanLinkInfo info = parse_can_link_info(can_link(0, false));
  EXPECT_EQ(info.kind, "can");
  EXPECT_FALSE(info.bitrate_bps.has_value());
}

TEST(CanLinkInfo, ALinkWithoutLinkInfoHasNoKind) {
  LinkMessage m;
  m.put_string(IFLA_IFNAME, "lo");
  const CanLinkInfo info = parse_can_link_info(m.bytes());
  EXPECT_EQ(info.kind, "");
  EXPECT_FALSE(info.bitrate_bps.has_value());
}

// Each prefix in a buffer of exactly its size, so that a sanitizer build sees any read past it.
TEST(CanLinkInfo, EveryTruncationOfAValidMessageThrows) {
  const std::vector<std::uint8_t> whole = can_link(500000);
  for (std::size_t n = 0; n < whole.size(); ++n) {
    const std::vector<std::uint8_t> cut(whole.begin(), whole.begin() + static_cast<long>(n));
    EXPECT_THROW((void)parse_can_link_info(cut), std::runtime_error) << n << " bytes";
  }
}

// Cut, and the header made to agree (nlmsg_len = what is left): then the attributes themselves
// are short, and the nests' lengths run past the end. Refused, or read without the cut part: a
// bitrate only when the whole bit timing (and its nests) is left, and then the message's.
TEST(CanLinkInfo, ATruncationWhoseHeaderAgreesIsRefusedByItsAttributes) {
  const std::vector<std::uint8_t> whole = can_link(500000);
  const std::size_t timing_end = bit_timing_attribute(whole) + RTA_LENGTH(sizeof(can_bittiming));
  int refused = 0;
  for (std::size_t n = sizeof(nlmsghdr); n < whole.size(); ++n) {
    std::vector<std::uint8_t> cut(whole.begin(), whole.begin() + static_cast<long>(n));
    const auto len = static_cast<std::uint32_t>(n);
    std::memcpy(cut.data() + offsetof(nlmsghdr, nlmsg_len), &len, sizeof len);
    try {
      const CanLinkInfo r = parse_can_link_info(cut);
      if (r.bitrate_bps) {
        EXPECT_GT(n, timing_end) << "a bitrate from a cut bit timing";
        EXPECT_EQ(*r.bitrate_bps, 500000u) << n << " bytes";
      }
    } catch (const std::runtime_error&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 0) << "the attribute walk refused none";
}

// The header's length fits, an attribute inside does not: its length runs past its nest.
TEST(CanLinkInfo, AnAttributeLongerThanItsMessageThrowsNamingIt) {
  std::vector<std::uint8_t> m = can_link(500000);
  const std::size_t at = bit_timing_attribute(m);
  rtattr a;
  std::memcpy(&a, m.data() + at, sizeof a);
  a.rta_len = 0xFFF0;
  std::memcpy(m.data() + at, &a, sizeof a);
  try {
    (void)parse_can_link_info(m);
    ADD_FAILURE() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("IFLA_INFO_DATA"), std::string::npos) << e.what();
  }
  a.rta_len = 2;  // shorter than its own header
  std::memcpy(m.data() + at, &a, sizeof a);
  EXPECT_THROW((void)parse_can_link_info(m), std::runtime_error);
}

TEST(CanLinkInfo, ABitTimingShorterThanItsStructThrows) {
  LinkMessage m;
  const std::size_t info = m.open(IFLA_LINKINFO);
  m.put_string(IFLA_INFO_KIND, "can");
  const std::size_t data = m.open(IFLA_INFO_DATA);
  const std::uint32_t bitrate = 500000;
  m.put(IFLA_CAN_BITTIMING, &bitrate, sizeof bitrate);
  m.close(data);
  m.close(info);
  EXPECT_THROW((void)parse_can_link_info(m.bytes()), std::runtime_error);
}

TEST(CanLinkInfo, AnotherMessageTypeThrows) {
  std::vector<std::uint8_t> m = can_link(500000);
  nlmsghdr h;
  std::memcpy(&h, m.data(), sizeof h);
  h.nlmsg_type = NLMSG_ERROR;
  std::memcpy(m.data(), &h, sizeof h);
  EXPECT_THROW((void)parse_can_link_info(m), std::runtime_error);
}

// Every byte of a valid message set to 0xFF in turn and to 0x00 in turn: refused or read, never
// read past the buffer (meant for the sanitizer builds).
// Read in bounds is the sanitizers' check (scripts/test runs the unit tests under ASan and
// UBSan); here: whatever a corrupt byte makes of the message, a bitrate comes only with kind can.
TEST(CanLinkInfo, AnyOneCorruptByteIsRefusedOrReadInBounds) {
  const std::vector<std::uint8_t> whole = can_link(500000);
  for (const std::uint8_t value : {std::uint8_t{0xFF}, std::uint8_t{0x00}}) {
    for (std::size_t i = 0; i < whole.size(); ++i) {
      std::vector<std::uint8_t> m = whole;
      m[i] = value;
      try {
        const CanLinkInfo r = parse_can_link_info(m);
        if (r.bitrate_bps) {
          EXPECT_EQ(r.kind, "can") << "byte " << i;
        }
      } catch (const std::runtime_error&) {
      }
    }
  }
}

TEST(CanLinkInfo, AMismatchNamesTheInterfaceBothBitratesAndTheKey) {
  const CanLinkInfo at_500k{"can", 500000};
  const std::string p = problem(at_500k, 1e6);
  for (const char* part : {"can0", "500000", "1000000", "devices.can_bitrate_bps", "BitRate="})
    EXPECT_NE(p.find(part), std::string::npos) << part << " in: " << p;
  EXPECT_EQ(p.find("1e+06"), std::string::npos) << p;
}

TEST(CanLinkInfo, ACanLinkWithoutBitTimingIsAProblemNamingTheKey) {
  const std::string p = problem(CanLinkInfo{"can", std::nullopt}, 500000, "can1");
  for (const char* part : {"can1", "not set", "500000", "devices.can_bitrate_bps"})
    EXPECT_NE(p.find(part), std::string::npos) << part << " in: " << p;
}

TEST(CanLinkInfo, AMatchingOrVirtualLinkIsNoProblem) {
  EXPECT_EQ(can_bitrate_problem("can0", CanLinkInfo{"can", 1000000}, 1e6), std::nullopt);
  EXPECT_EQ(can_bitrate_problem("can0", CanLinkInfo{"can", 500000}, 500000), std::nullopt);
  EXPECT_EQ(can_bitrate_problem("vcan0", CanLinkInfo{"vcan", std::nullopt}, 1e6), std::nullopt);
  EXPECT_EQ(can_bitrate_problem("vxcan0", CanLinkInfo{"vxcan", std::nullopt}, 1e6), std::nullopt);
}

TEST(CanLinkInfo, TheLogLineSaysWhatWasFound) {
  EXPECT_EQ(can_link_summary("can0", CanLinkInfo{"can", 1000000}),
            "CAN can0: kind can, 1000000 bit/s as configured");
  EXPECT_EQ(can_link_summary("vcan0", CanLinkInfo{"vcan", std::nullopt}),
            "CAN vcan0: virtual (vcan), no bitrate to check");
}

// The kernel's own answer: loopback has no rtnl_link_ops, hence no IFLA_LINKINFO.
TEST(CanLinkInfo, LoopbackReadsAsNoKind) {
  const CanLinkInfo lo = read_can_link_info("lo");
  EXPECT_EQ(lo.kind, "");
  EXPECT_FALSE(lo.bitrate_bps.has_value());
}

TEST(CanLinkInfo, ANonexistentInterfaceThrowsNamingIt) {
  try {
    (void)read_can_link_info("nocan9");
    ADD_FAILURE() << "no throw";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("nocan9"), std::string::npos) << what;
    EXPECT_NE(what.find("does not exist"), std::string::npos) << what;
  }
  EXPECT_THROW((void)read_can_link_info("a-name-longer-than-ifnamsiz"), std::runtime_error);
}

}  // namespace
}  // namespace balancer
