#pragma once
// Lock-free single-producer / single-consumer ring that keeps the newest N values: when the
// consumer falls behind, the producer overwrites the oldest slot instead of waiting, and the
// consumer counts what it missed. For telemetry, where a late sample is worth less than a fresh
// one and the real-time producer must never block.
//
// Each slot is a seqlock: the producer marks it busy, stores the value's words (atomics, so no
// data race even while the consumer reads), then stamps it with the value's index. The consumer
// accepts a copy only if the stamp was the index it wanted before and after copying. The words
// are stored with release and loaded with acquire instead of relaxed accesses between fences:
// a consumer that loads a word of a newer value then also sees that value's busy mark, and no
// fence is needed (which ThreadSanitizer could not follow). On x86-64 both are plain moves.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace balancer {

template <typename T, std::size_t N>
class LatestRing {
  static_assert(std::is_trivially_copyable_v<T>, "ring elements are copied as bytes");
  static_assert(N >= 2 && (N & (N - 1)) == 0, "capacity must be a power of two");
  static constexpr std::size_t kWords = (sizeof(T) + 7) / 8;
  static constexpr std::uint64_t kBusy = ~std::uint64_t{0};

 public:
  /// Producer side, realtime: never blocks, never fails.
  void push(const T& v) noexcept {
    const std::uint64_t i = head_.load(std::memory_order_relaxed);
    Slot& s = slots_[i & (N - 1)];
    s.stamp.store(kBusy, std::memory_order_relaxed);
    std::array<std::uint64_t, kWords> words{};
    std::memcpy(words.data(), &v, sizeof(T));
    for (std::size_t w = 0; w < kWords; ++w) s.words[w].store(words[w], std::memory_order_release);
    s.stamp.store(i + 1, std::memory_order_release);
    head_.store(i + 1, std::memory_order_release);
  }

  /// Consumer side: the oldest value still held, or false when none is new. Values overwritten
  /// before they could be read are added to dropped().
  bool pop(T& out) noexcept {
    for (;;) {
      const std::uint64_t head = head_.load(std::memory_order_acquire);
      if (next_ == head) return false;
      if (head - next_ > N) {  // lapped: the oldest ones are gone
        dropped_ += head - N - next_;
        next_ = head - N;
      }
      const Slot& s = slots_[next_ & (N - 1)];
      const std::uint64_t before = s.stamp.load(std::memory_order_acquire);
      std::array<std::uint64_t, kWords> words;
      for (std::size_t w = 0; w < kWords; ++w)
        words[w] = s.words[w].load(std::memory_order_acquire);
      const std::uint64_t after = s.stamp.load(std::memory_order_relaxed);
      if (before == next_ + 1 && after == before) {
        std::memcpy(static_cast<void*>(&out), words.data(), sizeof(T));
        read_.store(++next_, std::memory_order_release);
        return true;
      }
      // Overwritten while we looked: that value is lost; retry with the oldest one left.
      ++dropped_;
      read_.store(++next_, std::memory_order_release);
    }
  }

  /// Consumer side: values the producer overwrote before the consumer read them.
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_; }
  /// Either side: values pushed so far.
  [[nodiscard]] std::uint64_t pushed() const noexcept {
    return head_.load(std::memory_order_acquire);
  }
  /// Producer side: values pushed that the consumer has not taken yet (a lockstep loop, whose
  /// time is simulated, waits on it instead of overwriting; the robot's loop never does).
  [[nodiscard]] std::uint64_t backlog() const noexcept {
    return head_.load(std::memory_order_relaxed) - read_.load(std::memory_order_acquire);
  }
  static constexpr std::size_t capacity() noexcept { return N; }

 private:
  struct Slot {
    std::atomic<std::uint64_t> stamp{0};  ///< index + 1 of the value held, kBusy while written
    std::array<std::atomic<std::uint64_t>, kWords> words{};
  };
  alignas(64) std::atomic<std::uint64_t> head_{0};
  alignas(64) std::uint64_t next_ = 0;  // consumer only
  std::uint64_t dropped_ = 0;           // consumer only
  std::atomic<std::uint64_t> read_{0};  // next_, published for backlog()
  std::array<Slot, N> slots_{};
};

}  // namespace balancer
