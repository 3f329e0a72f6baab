#include "balancer/signal/spectrum.hpp"

#include <cmath>
#include <complex>
#include <numbers>
#include <numeric>
#include <stdexcept>

namespace balancer {
namespace {

// In-place iterative radix-2 Cooley-Tukey; x.size() is a power of two.
void fft(std::vector<std::complex<double>>& x) {
  const std::size_t n = x.size();
  for (std::size_t i = 1, j = 0; i < n; ++i) {
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(x[i], x[j]);
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {
    const double angle = -2.0 * std::numbers::pi / static_cast<double>(len);
    const std::complex<double> w_len(std::cos(angle), std::sin(angle));
    for (std::size_t i = 0; i < n; i += len) {
      std::complex<double> w(1.0, 0.0);
      for (std::size_t k = 0; k < len / 2; ++k) {
        const auto u = x[i + k];
        const auto v = x[i + k + len / 2] * w;
        x[i + k] = u + v;
        x[i + k + len / 2] = u - v;
        w *= w_len;
      }
    }
  }
}

}  // namespace

Spectrum amplitude_spectrum(std::span<const double> x, double fs) {
  if (x.size() < 4) throw std::invalid_argument("amplitude_spectrum: need at least 4 samples");
  const std::size_t n = x.size();
  std::size_t padded = 1;
  while (padded < n) padded <<= 1;
  padded <<= 1;  // interpolate the spectrum 2x
  const double mean = std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(n);
  std::vector<std::complex<double>> buf(padded, 0.0);
  double window_sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * static_cast<double>(i) /
                                          static_cast<double>(n - 1));
    window_sum += w;
    buf[i] = (x[i] - mean) * w;
  }
  fft(buf);
  Spectrum s;
  const std::size_t bins = padded / 2 + 1;
  s.frequency_hz.resize(bins);
  s.amplitude.resize(bins);
  for (std::size_t k = 0; k < bins; ++k) {
    s.frequency_hz[k] = static_cast<double>(k) * fs / static_cast<double>(padded);
    s.amplitude[k] = 2.0 * std::abs(buf[k]) / window_sum;
  }
  return s;
}

SpectralPeak highest_peak(const Spectrum& s, double lo_hz, double hi_hz) {
  SpectralPeak best;
  for (std::size_t k = 1; k + 1 < s.amplitude.size(); ++k) {
    const double f = s.frequency_hz[k];
    if (f < lo_hz || f > hi_hz) continue;
    const double a = s.amplitude[k];
    if (a >= s.amplitude[k - 1] && a >= s.amplitude[k + 1] && a > best.amplitude) {
      best.frequency_hz = f;
      best.amplitude = a;
    }
  }
  best.amplitude_db = best.amplitude > 0.0 ? 20.0 * std::log10(best.amplitude) : -HUGE_VAL;
  return best;
}

}  // namespace balancer
