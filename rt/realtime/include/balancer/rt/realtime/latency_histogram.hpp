#pragma once
// Online histogram of durations with 1 us buckets up to 20 ms (and one overflow bucket):
// recording is O(1) and allocation-free; percentiles are read at the end.

#include <array>
#include <cstdint>

namespace balancer {

class LatencyHistogram {
 public:
  static constexpr int kBuckets = 20000;  ///< 0..19999 us; above: overflow
  /// Realtime.
  void record_ns(std::int64_t ns) noexcept {
    const std::int64_t us = ns < 0 ? 0 : ns / 1000;
    ++(us < kBuckets ? counts_[static_cast<std::size_t>(us)] : overflow_);
    ++n_;
    if (ns > max_ns_) max_ns_ = ns;
  }
  [[nodiscard]] std::uint64_t count() const noexcept { return n_; }
  [[nodiscard]] double max_us() const noexcept { return n_ ? max_ns_ / 1000.0 : 0.0; }
  [[nodiscard]] std::int64_t max_ns() const noexcept { return max_ns_; }
  /// The samples in [us, us + 1) microseconds; us must be within 0..kBuckets-1.
  [[nodiscard]] std::uint64_t bucket(int us) const noexcept {
    return counts_[static_cast<std::size_t>(us)];
  }
  /// The samples of kBuckets microseconds and more.
  [[nodiscard]] std::uint64_t overflow() const noexcept { return overflow_; }
  /// The smallest bucket (us) below which at least fraction p of the samples lie; overflow
  /// samples read as the maximum.
  [[nodiscard]] double percentile_us(double p) const noexcept {
    if (n_ == 0) return 0.0;
    const auto need = static_cast<std::uint64_t>(p * static_cast<double>(n_) + 0.999999);
    std::uint64_t seen = 0;
    for (int i = 0; i < kBuckets; ++i) {
      seen += counts_[static_cast<std::size_t>(i)];
      if (seen >= need) return i + 1.0;  // upper edge of the bucket
    }
    return max_us();
  }

 private:
  std::array<std::uint32_t, kBuckets> counts_{};
  std::uint32_t overflow_ = 0;
  std::uint64_t n_ = 0;
  std::int64_t max_ns_ = 0;
};

}  // namespace balancer
