#pragma once
// What the devices of a robot standing still send in one 1 kHz cycle, for the benchmarks of the
// whole cycle: the IMU's two PGNs and each VESC's STATUS, STATUS_4, STATUS_5 and fault-code
// answer (the loop takes an answer whether or not it asked).

#include <linux/can.h>

#include <array>
#include <cstddef>

#include "balancer/drivers/devices_config.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/vesc_protocol.hpp"

namespace balancer::bench {

struct StillDevices {
  std::array<can_frame, 10> frames{};
  std::size_t n = 0;
  explicit StillDevices(const DevicesConfig& d) {
    frames[n++] = j1939::encode_angular_rate(3, d.imu_source_address, {});
    frames[n++] = j1939::encode_acceleration(2, d.imu_source_address, {0.0, 0.0, 9.81});
    for (const std::uint8_t id : {d.left_controller_id, d.right_controller_id}) {
      frames[n++] = vesc::encode_status1(id, {});
      frames[n++] = vesc::encode_status4(id, {35.0, 30.0, 0.0, 0.0});
      frames[n++] = vesc::encode_status5(id, {0, 12.0});
      frames[n++] = vesc::encode_fault_reply(id, d.host_id, 0);
    }
  }
};

}  // namespace balancer::bench
