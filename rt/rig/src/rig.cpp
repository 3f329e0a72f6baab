#include "balancer/rt/rig/rig.hpp"

namespace balancer {

ControllerSet::ControllerSet(const RobotParams& robot, const ControlConfig& control) {
  for (const ControllerKind k : kAllControllers)
    owned_[static_cast<std::size_t>(k)] = make_controller(k, robot, control);
}

LoopControllers ControllerSet::loop(ControllerKind active) const noexcept {
  LoopControllers lc;
  for (std::size_t i = 0; i < owned_.size(); ++i) lc.by_kind[i] = owned_[i].get();
  lc.active = active;
  return lc;
}

std::vector<can_filter> device_filters(const MotorDriver& left, const MotorDriver& right,
                                       const J1939Imu& imu) {
  std::vector<can_filter> out;
  for (const std::span<const can_filter> f : {left.filters(), right.filters(), imu.filters()})
    out.insert(out.end(), f.begin(), f.end());
  return out;
}

Rig::Rig(const Config& c)
    : left_(c.devices.left_controller_id, c.devices.host_id),
      right_(c.devices.right_controller_id, c.devices.host_id),
      imu_(c.devices.imu_source_address),
      controllers_(c.robot, c.control) {}

std::vector<can_filter> Rig::filters() const {
  return device_filters(left_, right_, imu_);
}

LoopDevices Rig::devices(CanBus& bus, As5047pEncoder& encoder) noexcept {
  return LoopDevices{bus, left_, right_, imu_, encoder};
}

LoopControllers Rig::controllers(ControllerKind active) const noexcept {
  return controllers_.loop(active);
}

}  // namespace balancer
