#pragma once
// Receives from a SocketCanBus until `out` is full or `wait` has passed (the vcan tests' polling).

#include <chrono>
#include <span>
#include <thread>

#include "balancer/drivers/socketcan_bus.hpp"

namespace balancer::test {

inline std::size_t receive_for(SocketCanBus& bus, std::span<RxFrame> out,
                               std::chrono::milliseconds wait) {
  std::size_t n = 0;
  const auto end = std::chrono::steady_clock::now() + wait;
  while (n < out.size() && std::chrono::steady_clock::now() < end) {
    n += bus.receive(out.subspan(n));
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return n;
}

}  // namespace balancer::test
