#include "balancer/drivers/vesc_motor.hpp"

namespace balancer {

VescMotor::VescMotor(std::uint8_t controller_id, std::uint8_t host_id) noexcept
    : id_(controller_id), host_id_(host_id) {
  // Every extended frame of this controller id with bits 28..16 zero (protocols.md 5.3), and
  // the short-buffer packets addressed to the host (the answers, from either VESC).
  filters_[0] = {CAN_EFF_FLAG | id_, CAN_EFF_FLAG | CAN_RTR_FLAG | 0x1FFF00FF};
  const auto answers = static_cast<std::uint32_t>(vesc::Packet::kProcessShortBuffer) << 8;
  filters_[1] = {CAN_EFF_FLAG | answers | host_id_, CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_EFF_MASK};
}

bool VescMotor::on_frame(const can_frame& f, std::int64_t rx_time_ns) noexcept {
  const auto a = vesc::address_of(f);
  if (!a) return false;
  if (const auto r = vesc::decode_fault_reply(f, host_id_)) {
    if (r->from != id_) return false;  // the other VESC's answer
    status_.fault_code = r->code;
    status_.last_fault_ns = rx_time_ns;
    ++status_.status_frames;
    return true;
  }
  if (a->controller_id != id_) return false;
  if (const auto s1 = vesc::decode_status1(f)) {
    status_.speed_erpm = s1->erpm;
    status_.current_A = s1->current_A;
    status_.duty = s1->duty;
    status_.last_status_ns = rx_time_ns;
  } else if (const auto s4 = vesc::decode_status4(f)) {
    status_.fet_temp_C = s4->fet_temp_C;
    status_.motor_temp_C = s4->motor_temp_C;
    status_.last_temp_ns = rx_time_ns;
  } else if (const auto s5 = vesc::decode_status5(f)) {
    status_.tachometer = s5->tachometer;
    status_.input_V = s5->input_V;
    status_.last_input_V_ns = rx_time_ns;
  } else if (a->packet == vesc::Packet::kStatus1 || a->packet == vesc::Packet::kStatus4 ||
             a->packet == vesc::Packet::kStatus5) {
    ++status_.rejected_frames;  // a status too short to decode: counted, not used
    return true;
  } else {
    return false;  // another packet of this id (a command to it, a status we do not use)
  }
  ++status_.status_frames;
  return true;
}

}  // namespace balancer
