// J1939 IMU: the identifier's fields, the ARI and ACCS decoders, their encoders, and the J1939Imu
// driver with its receive filters, on arbitrary frames (input format: can_input.hpp).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "balancer/drivers/can_bus.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/j1939_imu_driver.hpp"
#include "can_input.hpp"
#include "fuzz_check.hpp"

namespace {

using namespace balancer;

constexpr double kRadPerDeg = std::numbers::pi / 180.0;
constexpr unsigned kFirstInvalidRaw = 0xFB00;
constexpr unsigned kRaw250DegPerS = 64000;  // the encoder's clamp: (250 + 250) * 128
constexpr double kMaxRateRadS = (0xFAFF / 128.0 - 250.0) * kRadPerDeg;
constexpr double kMaxAccelMps2 = 0xFAFF * 0.01 - 320.0;

unsigned raw_u16(const std::uint8_t* b) {
  return b[0] | (b[1] << 8);
}

bool plain_extended(const can_frame& f) {
  return (f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) == CAN_EFF_FLAG;
}

// The fields come back together as the identifier, less a PDU1 frame's destination address.
void check_id(const can_frame& f, const std::optional<j1939::Id>& id) {
  FUZZ_CHECK(id.has_value() == plain_extended(f));
  if (!id) return;
  FUZZ_CHECK(id->priority <= 7);
  const bool pdu1 = ((f.can_id >> 16) & 0xFF) < 240;
  const std::uint32_t expected = pdu1 ? (f.can_id & ~0xFF00u) : f.can_id;
  FUZZ_CHECK(j1939::make_can_id(*id) == expected);
}

bool pgn_is(const std::optional<j1939::Id>& id, std::uint32_t pgn) {
  return id && id->pgn == pgn;
}

j1939::DecodeError expected_error(const can_frame& f, const std::optional<j1939::Id>& id,
                                  std::uint32_t pgn) {
  if (!pgn_is(id, pgn)) return j1939::DecodeError::kWrongPgn;
  if (f.len != 8) return j1939::DecodeError::kBadLength;
  for (int at = 0; at < 6; at += 2) {
    if (raw_u16(f.data + at) >= kFirstInvalidRaw) return j1939::DecodeError::kNotAvailable;
  }
  return j1939::DecodeError::kNone;  // the caller checks the figures of merit
}

void check_angular_rate(const can_frame& f, const std::optional<j1939::Id>& id) {
  const j1939::RateResult r = j1939::decode_angular_rate(f);
  const j1939::DecodeError before_merit = expected_error(f, id, j1939::kPgnAngularRate);
  if (before_merit != j1939::DecodeError::kNone) {
    FUZZ_CHECK(!r.value && r.error == before_merit);
    return;
  }
  if ((f.data[6] & 0x3) == static_cast<int>(j1939::Merit::kError)) {
    FUZZ_CHECK(!r.value && r.error == j1939::DecodeError::kSensorError);
    return;
  }
  FUZZ_CHECK(r.value && r.error == j1939::DecodeError::kNone);
  const j1939::AngularRate& v = *r.value;
  for (const double rate : {v.pitch_rad_s, v.roll_rad_s, v.yaw_rad_s}) {
    FUZZ_CHECK(std::isfinite(rate) && rate >= -250.0 * kRadPerDeg && rate <= kMaxRateRadS);
  }
  FUZZ_CHECK(v.latency_s >= 0.0 && v.latency_s <= 255 * 0.0005);
  // Re-encoded: the same raw values, but for the encoder's clamp at +250 deg/s and 250 steps of
  // latency, with merits written as functional.
  const can_frame e = j1939::encode_angular_rate(id->priority, id->source_address, v);
  FUZZ_CHECK(e.can_id == f.can_id && e.len == 8);
  for (int at = 0; at < 6; at += 2) {
    FUZZ_CHECK(raw_u16(e.data + at) == std::min(raw_u16(f.data + at), kRaw250DegPerS));
  }
  FUZZ_CHECK(e.data[7] == std::min<unsigned>(f.data[7], 250));
}

void check_acceleration(const can_frame& f, const std::optional<j1939::Id>& id) {
  const j1939::AccelResult r = j1939::decode_acceleration(f);
  const j1939::DecodeError before_merit = expected_error(f, id, j1939::kPgnAcceleration);
  if (before_merit != j1939::DecodeError::kNone) {
    FUZZ_CHECK(!r.value && r.error == before_merit);
    return;
  }
  bool merit_error = false;
  for (int axis = 0; axis < 3; ++axis) merit_error |= ((f.data[6] >> (2 * axis)) & 0x3) == 2;
  if (merit_error) {
    FUZZ_CHECK(!r.value && r.error == j1939::DecodeError::kSensorError);
    return;
  }
  FUZZ_CHECK(r.value && r.error == j1939::DecodeError::kNone);
  const j1939::Acceleration& v = *r.value;
  for (const double a : {v.lateral_mps2, v.longitudinal_mps2, v.vertical_mps2}) {
    FUZZ_CHECK(std::isfinite(a) && a >= -320.0 && a <= kMaxAccelMps2);
  }
  const can_frame e = j1939::encode_acceleration(id->priority, id->source_address, v);
  FUZZ_CHECK(e.can_id == f.can_id && e.len == 8);
  for (int at = 0; at < 6; at += 2) FUZZ_CHECK(raw_u16(e.data + at) == raw_u16(f.data + at));
}

// Any double through an encoder and back: within half a step of the clamped value; a non-finite
// one is sent as "not available", which the decoder refuses.
void check_encoders_on_any_value(std::uint8_t sa, double x) {
  const j1939::RateResult rate =
      j1939::decode_angular_rate(j1939::encode_angular_rate(3, sa, {x, x, x, {}, x}));
  const j1939::AccelResult accel =
      j1939::decode_acceleration(j1939::encode_acceleration(2, sa, {x, x, x}));
  if (!std::isfinite(x)) {
    FUZZ_CHECK(rate.error == j1939::DecodeError::kNotAvailable);
    FUZZ_CHECK(accel.error == j1939::DecodeError::kNotAvailable);
    return;
  }
  FUZZ_CHECK(rate.value && accel.value);
  const double rate_sent = std::clamp(x / kRadPerDeg, -250.0, 250.0) * kRadPerDeg;
  FUZZ_CHECK(std::abs(rate.value->pitch_rad_s - rate_sent) <= (0.5 / 128.0 + 1e-9) * kRadPerDeg);
  FUZZ_CHECK(rate.value->pitch_merit == j1939::Merit::kFunctional);
  FUZZ_CHECK(rate.value->latency_s >= 0.0 && rate.value->latency_s <= 250 * 0.0005);
  const double accel_sent = std::clamp(x, -320.0, kMaxAccelMps2);
  FUZZ_CHECK(std::abs(accel.value->vertical_mps2 - accel_sent) <= 0.005 + 1e-9);
}

// The driver consumes exactly the ARI and ACCS frames of its source address, and the kernel
// filters it asks for pass exactly those; each consumed frame is counted once.
void check_driver(J1939Imu& imu, std::uint8_t source_address, const can_frame& f,
                  const std::optional<j1939::Id>& id, std::int64_t rx_time_ns) {
  const J1939Imu::Counters before = imu.counters();
  const bool consumed = imu.on_frame(f, rx_time_ns);
  const bool ours = id && id->source_address == source_address &&
                    (id->pgn == j1939::kPgnAngularRate || id->pgn == j1939::kPgnAcceleration);
  FUZZ_CHECK(consumed == ours);
  FUZZ_CHECK(passes_filters(f, imu.filters(), 0) == ours);
  const J1939Imu::Counters& after = imu.counters();
  const std::uint64_t counted = (after.rate_frames - before.rate_frames) +
                                (after.accel_frames - before.accel_frames) +
                                (after.rejected - before.rejected);
  FUZZ_CHECK(counted == (consumed ? 1u : 0u));
  if (after.rate_frames != before.rate_frames) {
    const auto r = j1939::decode_angular_rate(f);
    FUZZ_CHECK(r.value && imu.rate_time_ns() == rx_time_ns);
    FUZZ_CHECK(imu.rate().pitch_rad_s == r.value->pitch_rad_s);
  }
  if (after.accel_frames != before.accel_frames) {
    const auto a = j1939::decode_acceleration(f);
    FUZZ_CHECK(a.value && imu.accel_time_ns() == rx_time_ns);
    FUZZ_CHECK(imu.acceleration().vertical_mps2 == a.value->vertical_mps2);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fuzz::CanInput in = fuzz::parse_can_input(data, size);
  J1939Imu imu(in.device_id);
  std::int64_t rx_time_ns = 0;
  for (const can_frame& f : in.frames) {
    const auto id = j1939::parse_can_id(f.can_id);
    check_id(f, id);
    check_angular_rate(f, id);
    check_acceleration(f, id);
    check_encoders_on_any_value(in.device_id, fuzz::data_as_double(f));
    check_driver(imu, in.device_id, f, id, rx_time_ns += 1000000);
  }
  return 0;
}
