#include "balancer/drivers/j1939_imu_driver.hpp"

namespace balancer {

J1939Imu::J1939Imu(std::uint8_t source_address) noexcept : sa_(source_address) {
  // One PGN from our source address, any priority (protocols.md 5.3, identify by PGN and SA).
  constexpr canid_t mask = CAN_EFF_FLAG | CAN_RTR_FLAG | 0x03FFFFFF;
  filters_[0] = {CAN_EFF_FLAG | (j1939::kPgnAngularRate << 8) | sa_, mask};
  filters_[1] = {CAN_EFF_FLAG | (j1939::kPgnAcceleration << 8) | sa_, mask};
}

bool J1939Imu::on_frame(const can_frame& f, std::int64_t rx_time_ns) noexcept {
  const auto id = j1939::parse_can_id(f.can_id);
  if (!id || id->source_address != sa_) return false;
  if (id->pgn == j1939::kPgnAngularRate) {
    const auto r = j1939::decode_angular_rate(f);
    if (!r.value) {
      ++counters_.rejected;
      return true;
    }
    rate_ = *r.value;
    rate_ns_ = rx_time_ns;
    ++counters_.rate_frames;
    return true;
  }
  if (id->pgn == j1939::kPgnAcceleration) {
    const auto a = j1939::decode_acceleration(f);
    if (!a.value) {
      ++counters_.rejected;
      return true;
    }
    accel_ = *a.value;
    accel_ns_ = rx_time_ns;
    ++counters_.accel_frames;
    return true;
  }
  return false;
}

}  // namespace balancer
