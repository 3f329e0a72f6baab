#include "balancer/drivers/vesc_motor.hpp"

namespace balancer {

VescMotor::VescMotor(std::uint8_t controller_id) noexcept : id_(controller_id) {
  // Every extended frame of this controller id with bits 28..16 zero (protocols.md 5.3).
  filters_[0] = {CAN_EFF_FLAG | id_, CAN_EFF_FLAG | CAN_RTR_FLAG | 0x1FFF00FF};
}

bool VescMotor::on_frame(const can_frame& f, std::int64_t rx_time_ns) noexcept {
  const auto a = vesc::address_of(f);
  if (!a || a->controller_id != id_) return false;
  if (const auto s1 = vesc::decode_status1(f)) {
    status_.speed_erpm = s1->erpm;
    status_.current_A = s1->current_A;
    status_.duty = s1->duty;
    status_.last_status_ns = rx_time_ns;
  } else if (const auto s5 = vesc::decode_status5(f)) {
    status_.tachometer = s5->tachometer;
    status_.input_V = s5->input_V;
    status_.last_input_V_ns = rx_time_ns;
  } else {
    return false;  // another packet of this id (our own command echoed, another status)
  }
  ++status_.status_frames;
  return true;
}

}  // namespace balancer
