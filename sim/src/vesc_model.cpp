#include "balancer/sim/vesc_model.hpp"

#include <cmath>

#include "balancer/drivers/vesc_protocol.hpp"

namespace balancer {

VescModel::VescModel(std::uint8_t id, double timeout_s, double status1_hz,
                     double status5_hz) noexcept
    : id_(id),
      timeout_s_(timeout_s),
      status1_period_s_(1.0 / status1_hz),
      status5_period_s_(1.0 / status5_hz) {}

bool VescModel::on_frame(const can_frame& f, double now_s) noexcept {
  const auto a = vesc::address_of(f);
  if (!a || (a->controller_id != id_ && a->controller_id != vesc::kBroadcastId)) return false;
  const auto d = vesc::decode_duty(f);
  if (!d) return false;
  duty_ = *d;
  last_command_s_ = now_s;  // timeout_reset()
  ++commands_;
  return true;
}

bool VescModel::timed_out(double now_s) const noexcept {
  return last_command_s_ >= 0.0 && now_s - last_command_s_ > timeout_s_;
}

std::optional<double> VescModel::duty(double now_s) const noexcept {
  if (last_command_s_ < 0.0 || timed_out(now_s) || std::abs(duty_) < 1e-5) return std::nullopt;
  return duty_;
}

VescModel::Due VescModel::due(double now_s) noexcept {
  Due d;
  if (now_s >= next_status1_s_) {
    d.status1 = true;
    next_status1_s_ = std::max(next_status1_s_ + status1_period_s_, now_s);
  }
  if (now_s >= next_status5_s_) {
    d.status5 = true;
    next_status5_s_ = std::max(next_status5_s_ + status5_period_s_, now_s);
  }
  return d;
}

}  // namespace balancer
