#pragma once
// SAE J1939 IMU messages as sent by the Aceinna OpenIMU300RI / MTLT family (and parsed by tcan's
// J1939 IMU driver): ARI 0xF02A angular rates, ACCS 0xF02D accelerations, SSI2 0xF029 slope.
// PDU2, DLC 8, little endian. shared/reference/protocols.md section 3.

#include <linux/can.h>

#include <cstdint>
#include <optional>

namespace balancer::j1939 {

inline constexpr std::uint32_t kPgnSlope = 0xF029;         ///< SSI2
inline constexpr std::uint32_t kPgnAngularRate = 0xF02A;   ///< ARI
inline constexpr std::uint32_t kPgnAcceleration = 0xF02D;  ///< ACCS

/// 29-bit identifier fields.
struct Id {
  std::uint8_t priority;
  std::uint32_t pgn;
  std::uint8_t source_address;
};
[[nodiscard]] std::uint32_t make_can_id(const Id& id) noexcept;  ///< with CAN_EFF_FLAG
/// Nothing for standard, RTR or error frames.
[[nodiscard]] std::optional<Id> parse_can_id(std::uint32_t can_id) noexcept;

/// Figure of merit (2 bits): 0 functional, 1 degraded, 2 error, 3 not available.
enum class Merit : std::uint8_t { kFunctional = 0, kDegraded = 1, kError = 2, kNotAvailable = 3 };

struct AngularRate {  ///< rad/s, about the IMU's pitch, roll and yaw axes
  double pitch_rad_s = 0.0;
  double roll_rad_s = 0.0;
  double yaw_rad_s = 0.0;
  Merit pitch_merit = Merit::kNotAvailable;
  double latency_s = 0.0;  ///< B7 at 0.5 ms/bit [UNVERIFIED scale]
};
struct Acceleration {  ///< m/s^2 along the IMU's lateral (X), longitudinal (Y), vertical (Z)
  double lateral_mps2 = 0.0;
  double longitudinal_mps2 = 0.0;
  double vertical_mps2 = 0.0;
};

/// Why a frame was not decoded (each is counted by the caller).
enum class DecodeError : std::uint8_t { kNone, kWrongPgn, kBadLength, kNotAvailable, kSensorError };

struct RateResult {
  std::optional<AngularRate> value;
  DecodeError error = DecodeError::kNone;
};
struct AccelResult {
  std::optional<Acceleration> value;
  DecodeError error = DecodeError::kNone;
};

/// ARI: 1/128 deg/s per bit, offset -250 deg/s. Raw >= 0xFB00 (error / not available) rejects
/// the frame, as does a pitch figure of merit of 2 (error).
[[nodiscard]] RateResult decode_angular_rate(const can_frame& f) noexcept;
/// ACCS: 0.01 m/s^2 per bit, offset -320 m/s^2.
[[nodiscard]] AccelResult decode_acceleration(const can_frame& f) noexcept;

/// Encoders (the simulator's IMU). Values are rounded to the nearest step and clamped to the
/// valid range; figures of merit are written as "functional".
[[nodiscard]] can_frame encode_angular_rate(std::uint8_t priority, std::uint8_t sa,
                                            const AngularRate& r) noexcept;
[[nodiscard]] can_frame encode_acceleration(std::uint8_t priority, std::uint8_t sa,
                                            const Acceleration& a) noexcept;

}  // namespace balancer::j1939
