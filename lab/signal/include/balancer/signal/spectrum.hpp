#pragma once
// Amplitude spectra of sampled signals, as the paper's FFT plots (Fig. 10, 12).

#include <span>
#include <vector>

namespace balancer {

struct Spectrum {
  std::vector<double> frequency_hz;
  std::vector<double> amplitude;  ///< single-sided amplitude of a sinusoid, in the signal's unit
};

/// Mean removed, Hann window, zero-padded to a power of two; amplitude corrected for the window so
/// that a sinusoid of amplitude A on a bin reads A. Throws std::invalid_argument on < 4 samples.
[[nodiscard]] Spectrum amplitude_spectrum(std::span<const double> x, double sample_rate_hz);

struct SpectralPeak {
  double frequency_hz = 0.0;
  double amplitude = 0.0;
  double amplitude_db = 0.0;  ///< 20*log10(amplitude)
};

/// The highest local maximum with lo_hz <= f <= hi_hz; amplitude 0 if the band is empty.
[[nodiscard]] SpectralPeak highest_peak(const Spectrum& s, double lo_hz, double hi_hz);

}  // namespace balancer
