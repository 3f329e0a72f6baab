#include "balancer/drivers/j1939_imu.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace balancer::j1939 {
namespace {

constexpr double kRadPerDeg = std::numbers::pi / 180.0;
constexpr std::uint16_t kFirstInvalidRaw = 0xFB00;  // 0xFB00..0xFFFF: error / not available

std::uint16_t get_u16(const std::uint8_t* b) noexcept {
  return static_cast<std::uint16_t>(b[0] | (b[1] << 8));
}
void put_u16(std::uint8_t* b, std::uint16_t v) noexcept {
  b[0] = static_cast<std::uint8_t>(v & 0xFF);
  b[1] = static_cast<std::uint8_t>(v >> 8);
}
// A non-finite value goes out as "not available" (0xFFFF), which every receiver rejects.
std::uint16_t to_raw(double value, double resolution, double offset) noexcept {
  if (!std::isfinite(value)) return 0xFFFF;
  const double raw = std::round((value - offset) / resolution);
  return static_cast<std::uint16_t>(
      std::clamp(raw, 0.0, static_cast<double>(kFirstInvalidRaw - 1)));
}

bool pgn_is(const can_frame& f, std::uint32_t pgn) noexcept {
  const auto id = parse_can_id(f.can_id);
  return id && id->pgn == pgn;
}

}  // namespace

std::uint32_t make_can_id(const Id& id) noexcept {
  return CAN_EFF_FLAG | (std::uint32_t{id.priority & 0x7u} << 26) | ((id.pgn & 0x3FFFF) << 8) |
         id.source_address;
}

std::optional<Id> parse_can_id(std::uint32_t can_id) noexcept {
  if ((can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != CAN_EFF_FLAG) return std::nullopt;
  const std::uint32_t id = can_id & CAN_EFF_MASK;
  std::uint32_t pgn = (id & 0x03FFFF00) >> 8;
  if (((pgn >> 8) & 0xFF) < 240) pgn &= 0x3FF00;  // PDU1: the PS byte is a destination address
  return Id{static_cast<std::uint8_t>(id >> 26), pgn, static_cast<std::uint8_t>(id & 0xFF)};
}

RateResult decode_angular_rate(const can_frame& f) noexcept {
  if (!pgn_is(f, kPgnAngularRate)) return {std::nullopt, DecodeError::kWrongPgn};
  if (f.len != 8) return {std::nullopt, DecodeError::kBadLength};
  const std::uint16_t raw[3] = {get_u16(f.data), get_u16(f.data + 2), get_u16(f.data + 4)};
  if (raw[0] >= kFirstInvalidRaw || raw[1] >= kFirstInvalidRaw || raw[2] >= kFirstInvalidRaw) {
    return {std::nullopt, DecodeError::kNotAvailable};
  }
  AngularRate r;
  r.pitch_merit = static_cast<Merit>(f.data[6] & 0x3);
  if (r.pitch_merit == Merit::kError) return {std::nullopt, DecodeError::kSensorError};
  auto rate = [](std::uint16_t v) { return (v / 128.0 - 250.0) * kRadPerDeg; };
  r.pitch_rad_s = rate(raw[0]);
  r.roll_rad_s = rate(raw[1]);
  r.yaw_rad_s = rate(raw[2]);
  r.latency_s = f.data[7] * 0.0005;
  return {r, DecodeError::kNone};
}

AccelResult decode_acceleration(const can_frame& f) noexcept {
  if (!pgn_is(f, kPgnAcceleration)) return {std::nullopt, DecodeError::kWrongPgn};
  if (f.len != 8) return {std::nullopt, DecodeError::kBadLength};
  const std::uint16_t raw[3] = {get_u16(f.data), get_u16(f.data + 2), get_u16(f.data + 4)};
  if (raw[0] >= kFirstInvalidRaw || raw[1] >= kFirstInvalidRaw || raw[2] >= kFirstInvalidRaw) {
    return {std::nullopt, DecodeError::kNotAvailable};
  }
  for (int axis = 0; axis < 3; ++axis) {
    if (((f.data[6] >> (2 * axis)) & 0x3) == static_cast<int>(Merit::kError)) {
      return {std::nullopt, DecodeError::kSensorError};
    }
  }
  auto accel = [](std::uint16_t v) { return v * 0.01 - 320.0; };
  return {Acceleration{accel(raw[0]), accel(raw[1]), accel(raw[2])}, DecodeError::kNone};
}

can_frame encode_angular_rate(std::uint8_t priority, std::uint8_t sa,
                              const AngularRate& r) noexcept {
  can_frame f{};
  f.can_id = make_can_id({priority, kPgnAngularRate, sa});
  f.len = 8;
  auto raw = [](double rad_s) {
    // Clamped only when finite (a huge finite rate is full scale, also where the division
    // overflows): an infinity or NaN goes out as "not available", not as full scale.
    if (!std::isfinite(rad_s)) return to_raw(rad_s, 1.0 / 128.0, -250.0);
    return to_raw(std::clamp(rad_s / kRadPerDeg, -250.0, 250.0), 1.0 / 128.0, -250.0);
  };
  put_u16(f.data, raw(r.pitch_rad_s));
  put_u16(f.data + 2, raw(r.roll_rad_s));
  put_u16(f.data + 4, raw(r.yaw_rad_s));
  f.data[6] = 0xC0;  // merits functional (0); bits 6-7 reserved, sent as 1s
  f.data[7] =
      std::isfinite(r.latency_s)
          ? static_cast<std::uint8_t>(std::clamp(std::round(r.latency_s / 0.0005), 0.0, 250.0))
          : 0xFF;  // not available
  return f;
}

can_frame encode_acceleration(std::uint8_t priority, std::uint8_t sa,
                              const Acceleration& a) noexcept {
  can_frame f{};
  f.can_id = make_can_id({priority, kPgnAcceleration, sa});
  f.len = 8;
  put_u16(f.data, to_raw(a.lateral_mps2, 0.01, -320.0));
  put_u16(f.data + 2, to_raw(a.longitudinal_mps2, 0.01, -320.0));
  put_u16(f.data + 4, to_raw(a.vertical_mps2, 0.01, -320.0));
  f.data[6] = 0x80;  // merits functional; transmit-rate field 2, as the Aceinna firmware writes
  f.data[7] = 0x00;
  return f;
}

}  // namespace balancer::j1939
