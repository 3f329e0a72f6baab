#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "balancer/signal/spectrum.hpp"

namespace balancer {
namespace {

TEST(Spectrum, FindsASinusoidsFrequencyAndAmplitude) {
  std::vector<double> x(8000);
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double t = static_cast<double>(i) / 1000.0;
    x[i] = 0.5 * std::sin(2 * std::numbers::pi * 35.0 * t) +
           2.0 * std::sin(2 * std::numbers::pi * 3.0 * t) + 1.0;
  }
  const Spectrum s = amplitude_spectrum(x, 1000.0);
  const SpectralPeak above10 = highest_peak(s, 10.0, 500.0);
  EXPECT_NEAR(above10.frequency_hz, 35.0, 0.07);  // bin spacing 1000/16384 Hz
  EXPECT_NEAR(above10.amplitude, 0.5, 0.02);      // Hann with 2x zero padding: scalloping < 4 %
  EXPECT_NEAR(above10.amplitude_db, 20 * std::log10(0.5), 0.35);
  const SpectralPeak all = highest_peak(s, 0.5, 500.0);
  EXPECT_NEAR(all.frequency_hz, 3.0, 0.07);
  EXPECT_NEAR(all.amplitude, 2.0, 0.08);
}

TEST(Spectrum, EmptyBandHasNoPeakAndShortInputIsAnError) {
  std::vector<double> flat(100, 1.0);
  EXPECT_EQ(highest_peak(amplitude_spectrum(flat, 1000.0), 10.0, 500.0).amplitude, 0.0);
  EXPECT_THROW((void)amplitude_spectrum(std::vector<double>{1.0, 2.0}, 1000.0),
               std::invalid_argument);
}

}  // namespace
}  // namespace balancer
