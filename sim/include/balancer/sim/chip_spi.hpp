#pragma once
// The simulator's AS5047P chip model behind the SpiDevice interface, in memory: the sibling of
// SocketSpi (balancer-sim's socket) and LinuxSpidev (the robot's chip) for the loop's tests and
// benchmarks in one process. Each frame is exchanged with the chip, at the angle `angle` gives,
// and reaches the master over a data line in the state `line` gives (healthy by default).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <utility>

#include "balancer/drivers/spi_device.hpp"
#include "balancer/sim/as5047p_server.hpp"

namespace balancer {

class ChipSpi final : public SpiDevice {
 public:
  explicit ChipSpi(
      std::function<std::uint16_t()> angle,
      std::function<EncoderLine()> line = [] { return EncoderLine::kHealthy; })
      : angle_(std::move(angle)), line_(std::move(line)) {}
  bool transfer(std::span<const std::uint16_t> tx, std::span<std::uint16_t> rx) noexcept override {
    const std::uint16_t counts = angle_();
    const EncoderLine line = line_();
    for (std::size_t i = 0; i < tx.size(); ++i)
      rx[i] = on_line(chip_.exchange(tx[i], counts), line);
    return true;
  }

 private:
  std::function<std::uint16_t()> angle_;
  std::function<EncoderLine()> line_;
  As5047pModel chip_;
};

}  // namespace balancer
