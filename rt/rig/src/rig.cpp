#include "balancer/rt/rig/rig.hpp"

namespace balancer {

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
