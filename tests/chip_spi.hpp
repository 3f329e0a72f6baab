#pragma once
// The simulator's AS5047P chip model (sim/) behind the SpiDevice interface, for the loop's tests
// without a socket: each frame is exchanged with the chip, at the angle `angle` gives.

#include <cstdint>
#include <functional>
#include <span>

#include "balancer/drivers/spi_device.hpp"
#include "balancer/sim/as5047p_server.hpp"

namespace balancer::test {

class ChipSpi final : public SpiDevice {
 public:
  explicit ChipSpi(std::function<std::uint16_t()> angle) : angle_(std::move(angle)) {}
  bool transfer(std::span<const std::uint16_t> tx, std::span<std::uint16_t> rx) noexcept override {
    const std::uint16_t counts = angle_();
    for (std::size_t i = 0; i < tx.size(); ++i) rx[i] = chip_.exchange(tx[i], counts);
    return true;
  }

 private:
  std::function<std::uint16_t()> angle_;
  As5047pModel chip_;
};

}  // namespace balancer::test
