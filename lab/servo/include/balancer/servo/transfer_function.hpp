#pragma once
// A linear plant as a rational transfer function with optional input dead time,
//   G(s) = (b0 s^m + ... + bm) / (a0 s^n + ... + an) * exp(-s T),
// coefficients in descending powers of s, as MATLAB's tf() and scipy.signal take them.

#include <complex>
#include <string>
#include <vector>

namespace balancer {

struct TransferFunction {
  std::vector<double> num;  ///< descending powers of s
  std::vector<double> den;  ///< descending powers of s; leading coefficient non-zero
  double delay_s = 0.0;     ///< input dead time T >= 0

  /// Set-up: throws std::invalid_argument naming what is wrong (empty, leading zero in den,
  /// improper: more zeros than poles, negative or non-finite delay or coefficients).
  void validate() const;
  /// G(s) at a complex s, dead time included.
  [[nodiscard]] std::complex<double> at(std::complex<double> s) const noexcept;
  /// G(jw).
  [[nodiscard]] std::complex<double> at_frequency(double w_rad_s) const noexcept {
    return at({0.0, w_rad_s});
  }
  /// Number of poles at s = 0 (trailing zeros of den): 1 for an integrating process.
  [[nodiscard]] int integrators() const noexcept;
};

/// "1,2.5,-3" -> {1, 2.5, -3}. Throws std::invalid_argument naming the bad item.
[[nodiscard]] std::vector<double> parse_coefficients(const std::string& text,
                                                     const std::string& what);

/// Polynomial product (descending powers), e.g. to build (1+s)^4.
[[nodiscard]] std::vector<double> poly_multiply(const std::vector<double>& a,
                                                const std::vector<double>& b);

}  // namespace balancer
