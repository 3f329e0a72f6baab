#include "balancer/rt/loop/receive.hpp"

#include <array>

namespace balancer {

std::uint64_t receive_frames(CanBus& bus, J1939Imu& imu, MotorDriver& left,
                             MotorDriver& right) noexcept {
  std::uint64_t unknown = 0;
  std::array<RxFrame, CanBus::kMaxBatch> rx;
  for (std::size_t n; (n = bus.receive(rx)) > 0;) {
    for (std::size_t i = 0; i < n; ++i) {
      const can_frame& f = rx[i].frame;
      const std::int64_t t = rx[i].rx_time_ns;
      if (!imu.on_frame(f, t) && !left.on_frame(f, t) && !right.on_frame(f, t)) ++unknown;
    }
    if (n < rx.size()) break;
  }
  return unknown;
}

void BusWatch::note_link(const CanBus& bus, std::int64_t loop_ns, EventLog& log) noexcept {
  if (bus.link_up() == link_up_) return;
  link_up_ = bus.link_up();
  log(loop_ns, LoopEvent::kCanLink, link_up_ ? 1 : 0);
}

void BusWatch::note_error_level(const CanBus& bus, std::int64_t loop_ns, EventLog& log) noexcept {
  if (bus.errors().level == level_) return;
  level_ = bus.errors().level;
  log(loop_ns, LoopEvent::kCanErrorLevel, static_cast<std::int64_t>(level_));
}

}  // namespace balancer
