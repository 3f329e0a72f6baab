#include "balancer/rt/loop/motor_output.hpp"

#include "balancer/rt/realtime/emergency_stop.hpp"

namespace balancer {

std::uint64_t MotorOutput::stop() noexcept {
  out_ = ControlOutput{};
  duty_ = {0.0, 0.0};
  drove_ = false;
  const bool sent_left = bus_.send(left_.stop_command());
  const bool sent_right = bus_.send(right_.stop_command());
  return (sent_left ? 0 : 1) + (sent_right ? 0 : 1);
}

std::uint64_t MotorOutput::drive(const ControlOutput& out, std::array<double, 2> duty) noexcept {
  out_ = out;
  duty_ = duty;
  const DriveGate gate;  // closed by a fatal signal's handler: its stops are the last frames
  if (!gate.open()) return 0;
  const bool sent_left = bus_.send(left_.duty_command(signs_[0] * duty[0]));
  const bool sent_right = bus_.send(right_.duty_command(signs_[1] * duty[1]));
  drove_ = true;
  return (sent_left ? 0 : 1) + (sent_right ? 0 : 1);
}

std::uint64_t MotorOutput::request_faults() noexcept {
  std::uint64_t failures = 0;
  for (MotorDriver* m : {&left_, &right_}) {
    if (!bus_.send(m->fault_request())) ++failures;
  }
  return failures;
}

}  // namespace balancer
