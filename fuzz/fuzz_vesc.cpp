// VESC CAN: address_of, the status, command and fault-code decoders, their encoders, and
// VescMotor::on_frame with its receive filters, on arbitrary frames (input format: can_input.hpp;
// the host id is balancerd's default, 254).

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "balancer/drivers/can_bus.hpp"
#include "balancer/drivers/devices_config.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "can_input.hpp"
#include "fuzz_check.hpp"

namespace {

using namespace balancer;

std::int64_t raw_i32(const std::uint8_t* b) {
  return static_cast<std::int32_t>((std::uint32_t{b[0]} << 24) | (std::uint32_t{b[1]} << 16) |
                                   (std::uint32_t{b[2]} << 8) | std::uint32_t{b[3]});
}
std::int64_t raw_i16(const std::uint8_t* b) {
  return static_cast<std::int16_t>((b[0] << 8) | b[1]);
}

// The encoders truncate toward zero, as the firmware does, so a decoded value whose product with
// the scale lands a hair below the integer goes out one count smaller in magnitude: allowed,
// anything further is a broken encoder.
bool same_or_one_count_toward_zero(std::int64_t encoded, std::int64_t original) {
  if (encoded == original) return true;
  return std::llabs(encoded - original) == 1 && std::llabs(encoded) < std::llabs(original);
}

void check_address(const can_frame& f, const std::optional<vesc::Address>& a) {
  const bool plain_extended =
      (f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) == CAN_EFF_FLAG;
  const bool vesc_id = ((f.can_id & CAN_EFF_MASK) >> 16) == 0;
  FUZZ_CHECK(a.has_value() == (plain_extended && vesc_id));
  if (!a) return;
  const std::uint32_t id = (static_cast<std::uint32_t>(a->packet) << 8) | a->controller_id;
  FUZZ_CHECK((f.can_id & CAN_EFF_MASK) == id);
}

// Each decoder: present exactly for its packet and length; finite; re-encodes to the same bytes
// (the scaled fields within the truncation's one count).
void check_status_decoders(const can_frame& f, const std::optional<vesc::Address>& a) {
  const auto is = [&](vesc::Packet p, unsigned min_len) {
    return a && a->packet == p && f.len >= min_len;
  };
  const auto s1 = vesc::decode_status1(f);
  FUZZ_CHECK(s1.has_value() == is(vesc::Packet::kStatus1, 8));
  if (s1) {
    FUZZ_CHECK(std::isfinite(s1->current_A) && std::isfinite(s1->duty));
    const can_frame e = vesc::encode_status1(a->controller_id, *s1);
    FUZZ_CHECK(e.can_id == f.can_id && e.len == 8);
    FUZZ_CHECK(raw_i32(e.data) == raw_i32(f.data));
    FUZZ_CHECK(same_or_one_count_toward_zero(raw_i16(e.data + 4), raw_i16(f.data + 4)));
    FUZZ_CHECK(same_or_one_count_toward_zero(raw_i16(e.data + 6), raw_i16(f.data + 6)));
  }
  const auto s4 = vesc::decode_status4(f);
  FUZZ_CHECK(s4.has_value() == is(vesc::Packet::kStatus4, 8));
  if (s4) {
    FUZZ_CHECK(std::isfinite(s4->fet_temp_C) && std::isfinite(s4->motor_temp_C) &&
               std::isfinite(s4->input_current_A) && std::isfinite(s4->pid_pos_deg));
    const can_frame e = vesc::encode_status4(a->controller_id, *s4);
    FUZZ_CHECK(e.can_id == f.can_id && e.len == 8);
    for (int at = 0; at < 8; at += 2) {
      FUZZ_CHECK(same_or_one_count_toward_zero(raw_i16(e.data + at), raw_i16(f.data + at)));
    }
  }
  const auto s5 = vesc::decode_status5(f);
  FUZZ_CHECK(s5.has_value() == is(vesc::Packet::kStatus5, 6));
  if (s5) {
    FUZZ_CHECK(std::isfinite(s5->input_V));
    const can_frame e = vesc::encode_status5(a->controller_id, *s5);
    FUZZ_CHECK(e.can_id == f.can_id);
    FUZZ_CHECK(raw_i32(e.data) == raw_i32(f.data));
    FUZZ_CHECK(same_or_one_count_toward_zero(raw_i16(e.data + 4), raw_i16(f.data + 4)));
  }
}

void check_command_decoders(const can_frame& f, const std::optional<vesc::Address>& a) {
  const auto duty = vesc::decode_duty(f);
  FUZZ_CHECK(duty.has_value() == (a && a->packet == vesc::Packet::kSetDuty && f.len >= 4));
  if (duty) {
    FUZZ_CHECK(std::isfinite(*duty));
    const can_frame e = vesc::set_duty(a->controller_id, *duty);
    FUZZ_CHECK(e.can_id == f.can_id && e.len == 4);
    const std::int64_t raw = raw_i32(f.data);
    if (std::abs(*duty) <= 1.0) {
      FUZZ_CHECK(same_or_one_count_toward_zero(raw_i32(e.data), raw));
    } else {
      FUZZ_CHECK(raw_i32(e.data) == (raw > 0 ? 100000 : -100000));  // clamped to +-1
    }
  }
  const auto amps = vesc::decode_current(f);
  FUZZ_CHECK(amps.has_value() == (a && a->packet == vesc::Packet::kSetCurrent && f.len == 4));
  if (amps) {
    FUZZ_CHECK(std::isfinite(*amps));
    const can_frame e = vesc::set_current(a->controller_id, *amps);
    FUZZ_CHECK(e.can_id == f.can_id && e.len == 4);
    FUZZ_CHECK(same_or_one_count_toward_zero(raw_i32(e.data), raw_i32(f.data)));
  }
}

// Any double, NaN and infinities included, must encode without undefined behaviour (UBSan's
// float-cast-overflow watches the casts) and as the header promises.
void check_encoders_on_any_value(std::uint8_t id, double x) {
  const can_frame duty = vesc::set_duty(id, x);
  const auto back = vesc::decode_duty(duty);
  FUZZ_CHECK(back && std::abs(*back) <= 1.0);
  if (!std::isfinite(x)) FUZZ_CHECK(*back == 0.0);  // refused: a stop, never a cast of NaN
  const auto amps = vesc::decode_current(vesc::set_current(id, x));
  FUZZ_CHECK(amps && std::isfinite(*amps));
  if (!std::isfinite(x)) FUZZ_CHECK(*amps == 0.0);
  const auto s1 = vesc::decode_status1(vesc::encode_status1(id, {0, x, x}));
  FUZZ_CHECK(s1 && std::isfinite(s1->current_A) && std::isfinite(s1->duty));
  const auto s4 = vesc::decode_status4(vesc::encode_status4(id, {x, x, x, x}));
  FUZZ_CHECK(s4 && std::isfinite(s4->pid_pos_deg));
  const auto s5 = vesc::decode_status5(vesc::encode_status5(id, {0, x}));
  FUZZ_CHECK(s5 && std::isfinite(s5->input_V));
}

// The fault-code exchange: request and answer decode as encoded, and a frame that decodes as
// either re-encodes to the same bytes (every byte of both is fixed or carried).
void check_fault_codec(const can_frame& f, const std::optional<vesc::Address>& a) {
  if (!a) {
    FUZZ_CHECK(!vesc::decode_fault_reply(f, 0) && !vesc::decode_fault_request(f, 0));
    return;
  }
  if (const auto reply = vesc::decode_fault_reply(f, a->controller_id)) {
    const can_frame e = vesc::encode_fault_reply(reply->from, a->controller_id, reply->code);
    FUZZ_CHECK(e.can_id == f.can_id && e.len == f.len && std::memcmp(e.data, f.data, 8) == 0);
  }
  if (const auto host = vesc::decode_fault_request(f, a->controller_id)) {
    const can_frame e = vesc::request_fault_code(a->controller_id, *host);
    FUZZ_CHECK(e.can_id == f.can_id && e.len == f.len && std::memcmp(e.data, f.data, 7) == 0);
  }
  const std::uint8_t code = f.data[7];
  FUZZ_CHECK(vesc::fault_name(code) != nullptr && *vesc::fault_name(code) != '\0');
  const auto reply = vesc::decode_fault_reply(
      vesc::encode_fault_reply(a->controller_id, f.data[0], code), f.data[0]);
  FUZZ_CHECK(reply && reply->from == a->controller_id && reply->code == code);
  const auto host = vesc::decode_fault_request(
      vesc::request_fault_code(a->controller_id, f.data[0]), a->controller_id);
  FUZZ_CHECK(host && *host == f.data[0]);
}

// The driver: what it consumes its own filters let through (else the kernel would hide it); a
// status of its id, or the answer to its fault request, is consumed and lands in status() as
// decoded; a status of its id too short to decode is counted.
void check_motor(VescMotor& motor, std::uint8_t host_id, const can_frame& f,
                 std::int64_t rx_time_ns) {
  const MotorStatus before = motor.status();
  const bool consumed = motor.on_frame(f, rx_time_ns);
  const MotorStatus& s = motor.status();
  if (consumed) FUZZ_CHECK(passes_filters(f, motor.filters(), 0));
  FUZZ_CHECK(std::isfinite(s.speed_erpm) && std::isfinite(s.current_A) && std::isfinite(s.duty) &&
             std::isfinite(s.input_V) && std::isfinite(s.fet_temp_C) &&
             std::isfinite(s.motor_temp_C));
  const auto a = vesc::address_of(f);
  if (!a) {
    FUZZ_CHECK(!consumed);
    return;
  }
  const auto consumed_once = [&] {
    FUZZ_CHECK(consumed && passes_filters(f, motor.filters(), 0));
    FUZZ_CHECK(s.status_frames == before.status_frames + 1);
  };
  if (const auto r = vesc::decode_fault_reply(f, host_id)) {
    if (r->from != motor.controller_id()) {
      FUZZ_CHECK(!consumed);  // the other VESC's answer
      return;
    }
    consumed_once();
    FUZZ_CHECK(s.fault_code == r->code && s.last_fault_ns == rx_time_ns);
    return;
  }
  if (a->controller_id != motor.controller_id()) {
    FUZZ_CHECK(!consumed && s.status_frames == before.status_frames);
    return;
  }
  if (const auto s1 = vesc::decode_status1(f)) {
    consumed_once();
    FUZZ_CHECK(s.speed_erpm == s1->erpm && s.current_A == s1->current_A && s.duty == s1->duty);
    FUZZ_CHECK(s.last_status_ns == rx_time_ns);
  } else if (const auto s4 = vesc::decode_status4(f)) {
    consumed_once();
    FUZZ_CHECK(s.fet_temp_C == s4->fet_temp_C && s.motor_temp_C == s4->motor_temp_C);
    FUZZ_CHECK(s.last_temp_ns == rx_time_ns);
  } else if (const auto s5 = vesc::decode_status5(f)) {
    consumed_once();
    FUZZ_CHECK(s.tachometer == s5->tachometer && s.input_V == s5->input_V);
    FUZZ_CHECK(s.last_input_V_ns == rx_time_ns);
  } else if (a->packet == vesc::Packet::kStatus1 || a->packet == vesc::Packet::kStatus4 ||
             a->packet == vesc::Packet::kStatus5) {
    FUZZ_CHECK(consumed && s.rejected_frames == before.rejected_frames + 1);
    FUZZ_CHECK(s.status_frames == before.status_frames);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fuzz::CanInput in = fuzz::parse_can_input(data, size);
  const std::uint8_t host_id = DevicesConfig{}.host_id;  // balancerd's default id on the bus
  VescMotor motor(in.device_id, host_id);
  std::int64_t rx_time_ns = 0;
  for (const can_frame& f : in.frames) {
    const auto a = vesc::address_of(f);
    check_address(f, a);
    check_status_decoders(f, a);
    check_command_decoders(f, a);
    check_fault_codec(f, a);
    check_encoders_on_any_value(in.device_id, fuzz::data_as_double(f));
    check_motor(motor, host_id, f, rx_time_ns += 1000000);
  }
  return 0;
}
