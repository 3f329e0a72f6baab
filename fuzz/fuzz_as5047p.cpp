// AS5047P: reply decoding (parity, EF, data), the spidev byte format, and As5047pEncoder::read
// against a chip whose every reply is the fuzzer's.
//
// Input: one byte whose bit 0 picks spidev's bits_per_word (0: 8, MSB first; 1: 16, CPU order),
// then one 5-byte record per read(): a byte whose bit 0 makes the transfer fail, and the two
// reply words' 4 bytes as they would arrive in spidev's receive buffer.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <numbers>
#include <span>

#include "balancer/drivers/as5047p.hpp"
#include "balancer/drivers/spi_device.hpp"
#include "fuzz_check.hpp"

namespace {

using namespace balancer;

constexpr std::size_t kRecordBytes = 5;
constexpr double kRadPerCount = 2.0 * std::numbers::pi / as5047p::kCountsPerTurn;

bool is_read_of(std::uint16_t word, std::uint16_t address) {
  return word == as5047p::read_command(address) && as5047p::parity_ok(word);
}

// spidev's frame format must carry a word out and back unchanged, one transfer per frame with
// chip select released between frames.
void check_spidev_format(const SpidevConfig& c, std::span<const std::uint16_t> tx) {
  std::uint8_t tx_bytes[2 * SpiDevice::kMaxFrames] = {};
  std::uint8_t rx_bytes[2 * SpiDevice::kMaxFrames] = {};
  spi_ioc_transfer xfers[SpiDevice::kMaxFrames];
  FUZZ_CHECK(build_spi_transfers(c, tx, tx_bytes, rx_bytes, xfers) == tx.size());
  std::uint16_t back[SpiDevice::kMaxFrames] = {};
  read_spi_words(c, tx_bytes, std::span(back, tx.size()));
  for (std::size_t i = 0; i < tx.size(); ++i) {
    FUZZ_CHECK(back[i] == tx[i]);
    FUZZ_CHECK(xfers[i].len == 2 && xfers[i].bits_per_word == c.bits_per_word);
    FUZZ_CHECK(xfers[i].cs_change == (i + 1 < tx.size() ? 1 : 0));
  }
}

// The chip: the fuzzer's replies through the spidev byte format, and a check of each command.
class ScriptedSpi final : public SpiDevice {
 public:
  ScriptedSpi(const SpidevConfig& c, const std::uint8_t* record) : c_(c), record_(record) {}
  bool transfer(std::span<const std::uint16_t> tx, std::span<std::uint16_t> rx) noexcept override {
    FUZZ_CHECK(tx.size() == 2 && rx.size() == tx.size());
    for (const std::uint16_t w : tx) FUZZ_CHECK(as5047p::parity_ok(w) && (w & 0x4000) != 0);
    sent_[0] = tx[0];
    sent_[1] = tx[1];
    check_spidev_format(c_, tx);
    if (record_[0] & 1) return false;
    read_spi_words(c_, record_ + 1, rx);
    received_[0] = rx[0];
    received_[1] = rx[1];
    return true;
  }
  void next(const std::uint8_t* record) { record_ = record; }
  std::uint16_t sent_[2] = {};
  std::uint16_t received_[2] = {};

 private:
  SpidevConfig c_;
  const std::uint8_t* record_;
};

// The driver's documented behaviour, stepped beside it (as5047p.hpp).
struct Expected {
  bool clear_error = false;     // the last angle reply had EF: read ERRFL next
  bool diaagc_pending = false;  // the last transfer succeeded and ended with a DIAAGC read
  bool have_angle = false;
  std::uint16_t last_counts = 0;
  double last_angle = 0.0;
};

void check_reading(const As5047pEncoder::Reading& r, const As5047pEncoder::Counters& before,
                   const As5047pEncoder::Counters& after, bool failed, const ScriptedSpi& spi,
                   Expected& e) {
  FUZZ_CHECK(after.reads == before.reads + 1);
  // A read that fails is counted once, under one reason; one that does not, nowhere.
  const auto failures = [](const As5047pEncoder::Counters& c) {
    return c.transfer_failures + c.parity_errors + c.error_flags + c.stuck_replies;
  };
  const std::uint64_t counted = failures(after) - failures(before);
  FUZZ_CHECK(counted <= 1);
  FUZZ_CHECK(r.valid == (counted == 0 && !e.clear_error));
  if (e.clear_error) {
    FUZZ_CHECK(is_read_of(spi.sent_[0], as5047p::kErrfl));
    FUZZ_CHECK(after.transfer_failures == before.transfer_failures + (failed ? 1 : 0));
    e.clear_error = failed;
    e.diaagc_pending = !failed;
    return;
  }
  FUZZ_CHECK(is_read_of(spi.sent_[0], as5047p::kAngleCom));
  FUZZ_CHECK(is_read_of(spi.sent_[1], as5047p::kDiaagc));
  if (failed) {
    FUZZ_CHECK(after.transfer_failures == before.transfer_failures + 1);
    e.diaagc_pending = false;
    return;
  }
  const as5047p::Reply diag = as5047p::decode(spi.received_[0]);
  const as5047p::Reply angle = as5047p::decode(spi.received_[1]);
  const bool lf_missing = e.diaagc_pending && diag.parity_ok && !diag.error_flag &&
                          (diag.data & as5047p::kDiaagcLf) == 0;
  e.diaagc_pending = true;
  if (lf_missing || spi.received_[0] == 0xFFFF || spi.received_[1] == 0xFFFF) {
    FUZZ_CHECK(after.stuck_replies == before.stuck_replies + 1);
    return;
  }
  if (!angle.parity_ok) {
    FUZZ_CHECK(after.parity_errors == before.parity_errors + 1);
    return;
  }
  if (angle.error_flag) {
    FUZZ_CHECK(after.error_flags == before.error_flags + 1);
    e.clear_error = true;
    return;
  }
  FUZZ_CHECK(r.counts == angle.data && r.counts < as5047p::kCountsPerTurn);
  // The angle is a whole number of counts, congruent to the reply's, and moved by at most half a
  // turn since the last valid reading (the unwrapping's contract).
  FUZZ_CHECK(std::isfinite(r.angle_rad));
  const double counts = r.angle_rad / kRadPerCount;
  const long long whole = std::llround(counts);
  FUZZ_CHECK(std::abs(counts - static_cast<double>(whole)) < 1e-6);
  FUZZ_CHECK(((whole % as5047p::kCountsPerTurn) + as5047p::kCountsPerTurn) %
                 as5047p::kCountsPerTurn ==
             r.counts);
  if (e.have_angle) FUZZ_CHECK(std::abs(r.angle_rad - e.last_angle) <= std::numbers::pi + 1e-9);
  if (!e.have_angle) FUZZ_CHECK(r.angle_rad == r.counts * kRadPerCount);  // turn count 0
  e.have_angle = true;
  e.last_counts = r.counts;
  e.last_angle = r.angle_rad;
}

// decode() takes a reply apart as data_reply() put it together.
void check_reply_codec(std::uint16_t word) {
  const as5047p::Reply r = as5047p::decode(word);
  FUZZ_CHECK(r.data == (word & 0x3FFF));
  const std::uint16_t rebuilt = as5047p::data_reply(r.data, r.error_flag);
  FUZZ_CHECK(as5047p::parity_ok(rebuilt));
  FUZZ_CHECK(r.parity_ok == (rebuilt == word));
  const as5047p::Reply again = as5047p::decode(rebuilt);
  FUZZ_CHECK(again.parity_ok && again.error_flag == r.error_flag && again.data == r.data);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  SpidevConfig c;
  c.bits_per_word = (data[0] & 1) ? 16 : 8;
  ScriptedSpi spi(c, data + 1);
  As5047pEncoder encoder(spi);
  Expected expected;
  for (std::size_t at = 1; at + kRecordBytes <= size; at += kRecordBytes) {
    spi.next(data + at);
    const As5047pEncoder::Counters before = encoder.counters();
    const As5047pEncoder::Reading r = encoder.read();
    const bool failed = (data[at] & 1) != 0;
    const bool clearing = expected.clear_error;
    check_reading(r, before, encoder.counters(), failed, spi, expected);
    // Reading ERRFL clears it; its content is the second reply, kept when its parity holds.
    const as5047p::Reply errfl = as5047p::decode(spi.received_[1]);
    if (clearing && !failed && errfl.parity_ok)
      FUZZ_CHECK(encoder.last_error_register() == errfl.data);
    if (!failed) {
      check_reply_codec(spi.received_[0]);
      check_reply_codec(spi.received_[1]);
    }
  }
  return 0;
}
