// The rig (label "unit"): the loop's drivers and controllers from the robot file alone, put on
// whichever bus and encoder the caller has.
#include <gtest/gtest.h>

#include <cstring>
#include <set>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/drivers/j1939_imu_driver.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/rig/rig.hpp"
#include "balancer/sim/chip_spi.hpp"

namespace balancer {
namespace {

const Config& robot() {
  static const Config c = load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  return c;
}

bool same(const std::vector<can_filter>& a, const std::vector<can_filter>& b) {
  return a.size() == b.size() &&
         std::memcmp(a.data(), b.data(), a.size() * sizeof(can_filter)) == 0;
}

// The devices section's addresses, and the bus's filters in the order balancerd has always
// opened its socket with: the left VESC's, the right's, then the IMU's.
TEST(Rig, ItsDriversAreTheDevicesSectionsAndItsFiltersTheirsInOrder) {
  Config c = robot();
  c.devices.left_controller_id = 7;
  c.devices.right_controller_id = 9;
  c.devices.imu_source_address = 0x42;
  const Rig rig(c);
  EXPECT_EQ(rig.left().controller_id(), 7);
  EXPECT_EQ(rig.right().controller_id(), 9);
  const VescMotor left(7, c.devices.host_id), right(9, c.devices.host_id);
  const J1939Imu imu(0x42);
  EXPECT_TRUE(same(rig.filters(), device_filters(left, right, imu)));
  EXPECT_FALSE(same(rig.filters(), device_filters(right, left, imu)));
}

TEST(Rig, TheLoopsDevicesAreItsDriversOnTheBusAndEncoderGiven) {
  Rig rig(robot());
  InMemoryCanBus bus(InMemoryCanBusConfig{});
  ChipSpi spi([] { return std::uint16_t{1000}; });
  As5047pEncoder encoder(spi);
  const LoopDevices d = rig.devices(bus, encoder);
  EXPECT_EQ(&d.bus, &bus);
  EXPECT_EQ(&d.left, &rig.left());
  EXPECT_EQ(&d.right, &rig.right());
  EXPECT_EQ(&d.imu, &rig.imu());
  EXPECT_EQ(&d.encoder, &encoder);
}

// Every controller, each once, whichever starts; the same ones each time asked.
TEST(Rig, ItHasEveryControllerAndTheGivenOneStarts) {
  const Rig rig(robot());
  const LoopControllers pid = rig.controllers(ControllerKind::kPid);
  EXPECT_EQ(pid.active, ControllerKind::kPid);
  std::set<const Controller*> distinct;
  for (const Controller* k : pid.by_kind) {
    EXPECT_NE(k, nullptr);
    distinct.insert(k);
  }
  EXPECT_EQ(distinct.size(), kAllControllers.size());
  EXPECT_EQ(rig.controllers(ControllerKind::kLqr).by_kind, pid.by_kind);
}

}  // namespace
}  // namespace balancer
