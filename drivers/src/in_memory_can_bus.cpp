#include "balancer/drivers/in_memory_can_bus.hpp"

#include <sys/socket.h>

#include <stdexcept>

namespace balancer {

InMemoryCanBus::InMemoryCanBus(InMemoryCanBusConfig c)
    : c_(std::move(c)), queue_(c_.queue_frames), load_(c_.bitrate_bps) {
  if (c_.queue_frames == 0 || c_.sent_frames == 0)
    throw std::invalid_argument("InMemoryCanBus: queue_frames and sent_frames must be > 0");
  sent_.reserve(c_.sent_frames);
}

bool InMemoryCanBus::deliver(const can_frame& f, std::int64_t rx_time_ns) {
  if (!passes_filters(f, c_.filters, c_.error_mask)) return false;
  if (queued_ == queue_.size()) {
    ++counters_.kernel_drops;
    return false;
  }
  queue_[(head_ + queued_) % queue_.size()] = {f, rx_time_ns};
  ++queued_;
  return true;
}

std::vector<can_frame> InMemoryCanBus::take_sent() {
  std::vector<can_frame> out(sent_.begin(), sent_.end());
  sent_.clear();  // keeps the capacity: send() never allocates
  return out;
}

std::size_t InMemoryCanBus::receive(std::span<RxFrame> out) noexcept {
  const std::size_t want = out.size() < kMaxBatch ? out.size() : kMaxBatch;
  std::size_t delivered = 0;
  while (delivered < want && queued_ > 0) {
    const RxFrame r = queue_[head_];
    head_ = (head_ + 1) % queue_.size();
    --queued_;
    if (r.frame.can_id & CAN_ERR_FLAG) {
      decode_error_frame(r.frame, errors_);
      continue;
    }
    ++counters_.rx_frames;
    load_.add(r.frame);
    out[delivered++] = r;
  }
  return delivered;
}

bool InMemoryCanBus::send(const can_frame& f) noexcept {
  if (!link_up_) {
    ++counters_.tx_errors;
    return false;
  }
  if (failing_sends_ > 0 || sent_.size() == sent_.capacity()) {
    if (failing_sends_ > 0) --failing_sends_;
    ++counters_.tx_enobufs;
    return false;
  }
  sent_.push_back(f);
  if (c_.mirror_fd >= 0) (void)::send(c_.mirror_fd, &f, sizeof f, MSG_DONTWAIT | MSG_NOSIGNAL);
  ++counters_.tx_frames;
  load_.add(f);
  return true;
}

}  // namespace balancer
