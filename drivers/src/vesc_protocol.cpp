#include "balancer/drivers/vesc_protocol.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace balancer::vesc {
namespace {

can_frame frame(Packet p, std::uint8_t id, std::uint8_t len) noexcept {
  can_frame f{};
  f.can_id = CAN_EFF_FLAG | (static_cast<std::uint32_t>(p) << 8) | id;
  f.len = len;
  return f;
}

void put_i32(std::uint8_t* b, std::int32_t v) noexcept {
  const auto u = static_cast<std::uint32_t>(v);
  b[0] = static_cast<std::uint8_t>(u >> 24);
  b[1] = static_cast<std::uint8_t>(u >> 16);
  b[2] = static_cast<std::uint8_t>(u >> 8);
  b[3] = static_cast<std::uint8_t>(u);
}
void put_i16(std::uint8_t* b, std::int16_t v) noexcept {
  const auto u = static_cast<std::uint16_t>(v);
  b[0] = static_cast<std::uint8_t>(u >> 8);
  b[1] = static_cast<std::uint8_t>(u);
}
std::int32_t get_i32(const std::uint8_t* b) noexcept {
  return static_cast<std::int32_t>((std::uint32_t{b[0]} << 24) | (std::uint32_t{b[1]} << 16) |
                                   (std::uint32_t{b[2]} << 8) | std::uint32_t{b[3]});
}
std::int16_t get_i16(const std::uint8_t* b) noexcept {
  return static_cast<std::int16_t>((b[0] << 8) | b[1]);
}

// The firmware truncates: (int32_t)(value * scale). Saturate first so no value overflows. A
// non-finite value is refused: it goes out as 0 (for a command, a stop), never as a cast of NaN.
std::int32_t scaled_i32(double v, double scale) noexcept {
  if (!std::isfinite(v)) return 0;
  const double x = std::clamp(v * scale, -2147483648.0, 2147483647.0);
  return static_cast<std::int32_t>(x);
}
std::int16_t scaled_i16(double v, double scale) noexcept {
  if (!std::isfinite(v)) return 0;
  return static_cast<std::int16_t>(std::clamp(v * scale, -32768.0, 32767.0));
}

bool is(const can_frame& f, Packet p, std::uint8_t min_len) noexcept {
  const auto a = address_of(f);
  return a && a->packet == p && f.len >= min_len;
}

}  // namespace

std::optional<Address> address_of(const can_frame& f) noexcept {
  if ((f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != CAN_EFF_FLAG)
    return std::nullopt;
  const std::uint32_t id = f.can_id & CAN_EFF_MASK;
  if ((id >> 16) != 0) return std::nullopt;
  return Address{static_cast<Packet>((id >> 8) & 0xFF), static_cast<std::uint8_t>(id & 0xFF)};
}

can_frame set_duty(std::uint8_t id, double duty) noexcept {
  can_frame f = frame(Packet::kSetDuty, id, 4);
  put_i32(f.data, std::isfinite(duty) ? scaled_i32(std::clamp(duty, -1.0, 1.0), 100000.0) : 0);
  return f;
}

can_frame set_current(std::uint8_t id, double amps) noexcept {
  can_frame f = frame(Packet::kSetCurrent, id, 4);
  put_i32(f.data, scaled_i32(amps, 1000.0));
  return f;
}

std::optional<Status1> decode_status1(const can_frame& f) noexcept {
  if (!is(f, Packet::kStatus1, 8)) return std::nullopt;
  return Status1{get_i32(f.data), get_i16(f.data + 4) / 10.0, get_i16(f.data + 6) / 1000.0};
}

std::optional<Status4> decode_status4(const can_frame& f) noexcept {
  if (!is(f, Packet::kStatus4, 8)) return std::nullopt;
  return Status4{get_i16(f.data) / 10.0, get_i16(f.data + 2) / 10.0, get_i16(f.data + 4) / 10.0,
                 get_i16(f.data + 6) / 50.0};
}

std::optional<Status5> decode_status5(const can_frame& f) noexcept {
  if (!is(f, Packet::kStatus5, 6)) return std::nullopt;
  return Status5{get_i32(f.data), get_i16(f.data + 4) / 10.0};
}

std::optional<double> decode_duty(const can_frame& f) noexcept {
  if (!is(f, Packet::kSetDuty, 4)) return std::nullopt;
  return get_i32(f.data) / 100000.0;
}

std::optional<double> decode_current(const can_frame& f) noexcept {
  if (!is(f, Packet::kSetCurrent, 4) || f.len != 4) return std::nullopt;
  return get_i32(f.data) / 1000.0;
}

can_frame encode_status1(std::uint8_t id, const Status1& s) noexcept {
  can_frame f = frame(Packet::kStatus1, id, 8);
  put_i32(f.data, s.erpm);
  put_i16(f.data + 4, scaled_i16(s.current_A, 10.0));
  put_i16(f.data + 6, scaled_i16(s.duty, 1000.0));
  return f;
}

can_frame encode_status4(std::uint8_t id, const Status4& s) noexcept {
  can_frame f = frame(Packet::kStatus4, id, 8);
  put_i16(f.data, scaled_i16(s.fet_temp_C, 10.0));
  put_i16(f.data + 2, scaled_i16(s.motor_temp_C, 10.0));
  put_i16(f.data + 4, scaled_i16(s.input_current_A, 10.0));
  put_i16(f.data + 6, scaled_i16(s.pid_pos_deg, 50.0));
  return f;
}

can_frame encode_status5(std::uint8_t id, const Status5& s) noexcept {
  can_frame f = frame(Packet::kStatus5, id, 8);
  put_i32(f.data, s.tachometer);
  put_i16(f.data + 4, scaled_i16(s.input_V, 10.0));
  return f;
}

const char* fault_name(std::uint8_t code) noexcept {
  static constexpr const char* kNames[] = {"NONE",
                                           "OVER_VOLTAGE",
                                           "UNDER_VOLTAGE",
                                           "DRV",
                                           "ABS_OVER_CURRENT",
                                           "OVER_TEMP_FET",
                                           "OVER_TEMP_MOTOR",
                                           "GATE_DRIVER_OVER_VOLTAGE",
                                           "GATE_DRIVER_UNDER_VOLTAGE",
                                           "MCU_UNDER_VOLTAGE",
                                           "BOOTING_FROM_WATCHDOG_RESET",
                                           "ENCODER_SPI",
                                           "ENCODER_SINCOS_BELOW_MIN_AMPLITUDE",
                                           "ENCODER_SINCOS_ABOVE_MAX_AMPLITUDE",
                                           "FLASH_CORRUPTION",
                                           "HIGH_OFFSET_CURRENT_SENSOR_1",
                                           "HIGH_OFFSET_CURRENT_SENSOR_2",
                                           "HIGH_OFFSET_CURRENT_SENSOR_3",
                                           "UNBALANCED_CURRENTS",
                                           "BRK",
                                           "RESOLVER_LOT",
                                           "RESOLVER_DOS",
                                           "RESOLVER_LOS",
                                           "FLASH_CORRUPTION_APP_CFG",
                                           "FLASH_CORRUPTION_MC_CFG",
                                           "ENCODER_NO_MAGNET",
                                           "ENCODER_MAGNET_TOO_STRONG",
                                           "PHASE_FILTER",
                                           "ENCODER_FAULT",
                                           "LV_OUTPUT_FAULT",
                                           "PHASE_OUTPUT_ERROR"};
  return code < std::size(kNames) ? kNames[code] : "unknown";
}

can_frame request_fault_code(std::uint8_t controller_id, std::uint8_t host_id) noexcept {
  can_frame f = frame(Packet::kProcessShortBuffer, controller_id, 7);
  f.data[0] = host_id;
  f.data[1] = 0;  // process, and send the answer back to data[0]
  f.data[2] = kCommGetValuesSelective;
  put_i32(f.data + 3, static_cast<std::int32_t>(kValuesFaultCode));
  return f;
}

std::optional<FaultReport> decode_fault_reply(const can_frame& f, std::uint8_t host_id) noexcept {
  const auto a = address_of(f);
  if (!a || a->packet != Packet::kProcessShortBuffer || a->controller_id != host_id || f.len != 8 ||
      f.data[1] != 1 || f.data[2] != kCommGetValuesSelective ||
      static_cast<std::uint32_t>(get_i32(f.data + 3)) != kValuesFaultCode)
    return std::nullopt;
  return FaultReport{f.data[0], f.data[7]};
}

std::optional<std::uint8_t> decode_fault_request(const can_frame& f,
                                                 std::uint8_t controller_id) noexcept {
  const auto a = address_of(f);
  if (!a || a->packet != Packet::kProcessShortBuffer || a->controller_id != controller_id ||
      f.len != 7 || f.data[1] != 0 || f.data[2] != kCommGetValuesSelective ||
      static_cast<std::uint32_t>(get_i32(f.data + 3)) != kValuesFaultCode)
    return std::nullopt;
  return f.data[0];
}

can_frame encode_fault_reply(std::uint8_t controller_id, std::uint8_t host_id,
                             std::uint8_t code) noexcept {
  can_frame f = frame(Packet::kProcessShortBuffer, host_id, 8);
  f.data[0] = controller_id;
  f.data[1] = 1;  // an answer: the receiver hands it to its packet handler
  f.data[2] = kCommGetValuesSelective;
  put_i32(f.data + 3, static_cast<std::int32_t>(kValuesFaultCode));
  f.data[7] = code;
  return f;
}

}  // namespace balancer::vesc
