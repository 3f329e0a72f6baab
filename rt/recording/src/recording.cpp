#include "balancer/rt/recording/recording.hpp"

#include <algorithm>

namespace balancer {
namespace {

RecordEntry bus_entry(RecordKind k, const CanBus& bus) noexcept {
  RecordEntry e;
  e.kind = k;
  e.link_up = bus.link_up();
  e.level = static_cast<std::uint8_t>(bus.errors().level);
  return e;
}

}  // namespace

std::size_t RecordingBus::receive(std::span<RxFrame> out) noexcept {
  const std::size_t n = inner_.receive(out);
  for (std::size_t i = 0; i < n; ++i) {
    RecordEntry e;
    e.kind = RecordKind::kReceived;
    e.t_ns = out[i].rx_time_ns;
    e.frame = out[i].frame;
    r_.push(e);
  }
  RecordEntry end = bus_entry(RecordKind::kReceiveEnd, inner_);
  end.n = static_cast<std::int64_t>(n);
  r_.push(end);
  return n;
}

bool RecordingBus::send(const can_frame& f) noexcept {
  const bool ok = inner_.send(f);
  RecordEntry e = bus_entry(RecordKind::kSent, inner_);
  e.ok = ok;
  e.t_ns = inner_.now_ns();
  e.frame = f;
  r_.push(e);
  return ok;
}

std::int64_t RecordingBus::now_ns() const noexcept {
  const std::int64_t t = inner_.now_ns();
  r_.mark(RecordKind::kBusNow, t);
  return t;
}

bool RecordingSpi::transfer(std::span<const std::uint16_t> tx,
                            std::span<std::uint16_t> rx) noexcept {
  const bool ok = inner_.transfer(tx, rx);
  RecordEntry e;
  e.kind = RecordKind::kSpi;
  e.ok = ok;
  const std::size_t n = std::min({tx.size(), rx.size(), e.spi_tx.size()});
  e.words = static_cast<std::uint8_t>(n);
  std::copy_n(tx.begin(), n, e.spi_tx.begin());
  std::copy_n(rx.begin(), n, e.spi_rx.begin());
  r_.push(e);
  return ok;
}

}  // namespace balancer
