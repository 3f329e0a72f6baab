#pragma once
// A VESC running a brushed DC motor (motor type "DC"), commanded by duty cycle. Its STATUS,
// STATUS_4 and STATUS_5 frames carry speed, current, duty, temperatures and input voltage; its
// fault code comes only as the answer to a COMM_GET_VALUES_SELECTIVE request, addressed to the
// host's own id.

#include <array>

#include "balancer/drivers/motor_driver.hpp"
#include "balancer/drivers/vesc_protocol.hpp"

namespace balancer {

class VescMotor final : public MotorDriver {
 public:
  VescMotor(std::uint8_t controller_id, std::uint8_t host_id) noexcept;
  [[nodiscard]] can_frame duty_command(double duty) const noexcept override {
    return vesc::set_duty(id_, duty);
  }
  [[nodiscard]] can_frame current_command(double amps) const noexcept override {
    return vesc::set_current(id_, amps);
  }
  [[nodiscard]] can_frame stop_command() const noexcept override {
    return vesc::set_duty(id_, 0.0);
  }
  [[nodiscard]] can_frame fault_request() const noexcept override {
    return vesc::request_fault_code(id_, host_id_);
  }
  bool on_frame(const can_frame& f, std::int64_t rx_time_ns) noexcept override;
  [[nodiscard]] const MotorStatus& status() const noexcept override { return status_; }
  [[nodiscard]] std::span<const can_filter> filters() const noexcept override { return filters_; }
  [[nodiscard]] std::uint8_t controller_id() const noexcept { return id_; }

 private:
  std::uint8_t id_;
  std::uint8_t host_id_;
  MotorStatus status_;
  std::array<can_filter, 2> filters_;
};

}  // namespace balancer
