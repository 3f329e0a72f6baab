#include "balancer/sim/vesc_model.hpp"

#include <algorithm>
#include <cmath>

#include "balancer/drivers/nanoseconds.hpp"
#include "balancer/drivers/vesc_protocol.hpp"

namespace balancer {
VescModel::VescModel(std::uint8_t id, double timeout_s, double status1_hz, double status4_hz,
                     double status5_hz) noexcept
    : id_(id),
      timeout_ns_(seconds_to_ns(timeout_s)),
      status1_period_ns_(seconds_to_ns(1.0 / status1_hz)),
      status4_period_ns_(seconds_to_ns(1.0 / status4_hz)),
      status5_period_ns_(seconds_to_ns(1.0 / status5_hz)) {}

bool VescModel::on_frame(const can_frame& f, std::int64_t now_ns) noexcept {
  const auto a = vesc::address_of(f);
  if (!a || (a->controller_id != id_ && a->controller_id != vesc::kBroadcastId)) return false;
  if (const auto host = vesc::decode_fault_request(f, id_)) {
    request_ = *host;
    return false;
  }
  const auto d = vesc::decode_duty(f);
  if (!d) return false;
  duty_ = *d;
  last_command_ns_ = now_ns;  // timeout_reset()
  ++commands_;
  return true;
}

bool VescModel::timed_out(std::int64_t now_ns) const noexcept {
  return last_command_ns_ >= 0 && now_ns - last_command_ns_ > timeout_ns_;
}

std::optional<double> VescModel::duty(std::int64_t now_ns) const noexcept {
  if (last_command_ns_ < 0 || timed_out(now_ns) || fault_ != 0 || std::abs(duty_) < 1e-5)
    return std::nullopt;
  return duty_;
}

std::optional<std::uint8_t> VescModel::take_request() noexcept {
  const std::optional<std::uint8_t> r = request_;
  request_.reset();
  return r;
}

VescModel::Due VescModel::due(std::int64_t now_ns) noexcept {
  Due d;
  if (now_ns >= next_status1_ns_) {
    d.status1 = true;
    next_status1_ns_ = std::max(next_status1_ns_ + status1_period_ns_, now_ns);
  }
  if (now_ns >= next_status4_ns_) {
    d.status4 = true;
    next_status4_ns_ = std::max(next_status4_ns_ + status4_period_ns_, now_ns);
  }
  if (now_ns >= next_status5_ns_) {
    d.status5 = true;
    next_status5_ns_ = std::max(next_status5_ns_ + status5_period_ns_, now_ns);
  }
  return d;
}

}  // namespace balancer
