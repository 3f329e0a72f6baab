#pragma once
// Lock-free single-producer / single-consumer ring of trivially copyable values: the RT thread
// pushes, a non-RT thread pops; neither ever blocks or allocates.

#include <array>
#include <atomic>
#include <cstddef>
#include <type_traits>

namespace balancer {

template <typename T, std::size_t N>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "ring elements are copied as bytes");
  static_assert(N >= 2 && (N & (N - 1)) == 0, "capacity must be a power of two");

 public:
  /// Producer side. False when full: the caller counts the loss.
  bool push(const T& v) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) == N) return false;
    slots_[head & (N - 1)] = v;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  /// Consumer side. False when empty.
  bool pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = slots_[tail & (N - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  static constexpr std::size_t capacity() noexcept { return N; }
  /// The producer or the consumer (not a third thread): how many are queued, a moment's view.
  [[nodiscard]] std::size_t backlog() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }

 private:
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
  std::array<T, N> slots_{};
};

}  // namespace balancer
