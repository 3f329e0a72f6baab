#include "balancer/servo/transfer_function.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace balancer {
namespace {

std::complex<double> horner(const std::vector<double>& p, std::complex<double> s) {
  std::complex<double> v = 0.0;
  for (const double c : p) v = v * s + c;
  return v;
}

}  // namespace

void TransferFunction::validate() const {
  if (num.empty()) throw std::invalid_argument("numerator: no coefficients");
  if (den.empty()) throw std::invalid_argument("denominator: no coefficients");
  for (const double c : num) {
    if (!std::isfinite(c)) throw std::invalid_argument("numerator: coefficient not finite");
  }
  for (const double c : den) {
    if (!std::isfinite(c)) throw std::invalid_argument("denominator: coefficient not finite");
  }
  if (den.front() == 0.0)
    throw std::invalid_argument("denominator: the leading coefficient must not be 0");
  std::size_t leading = 0;  // leading zeros of the numerator do not count as its degree
  while (leading + 1 < num.size() && num[leading] == 0.0) ++leading;
  if (num.size() - leading > den.size()) {
    throw std::invalid_argument("improper transfer function: the numerator's degree (" +
                                std::to_string(num.size() - leading - 1) +
                                ") exceeds the denominator's (" + std::to_string(den.size() - 1) +
                                ")");
  }
  bool all_zero = true;
  for (const double c : num) all_zero = all_zero && c == 0.0;
  if (all_zero) throw std::invalid_argument("numerator: all coefficients are 0");
  if (!std::isfinite(delay_s) || delay_s < 0.0)
    throw std::invalid_argument("delay: must be a finite number >= 0");
}

std::complex<double> TransferFunction::at(std::complex<double> s) const noexcept {
  return horner(num, s) / horner(den, s) * std::exp(-s * delay_s);
}

int TransferFunction::integrators() const noexcept {
  int n = 0;
  for (auto it = den.rbegin(); it != den.rend() && *it == 0.0; ++it) ++n;
  return n;
}

std::vector<double> parse_coefficients(const std::string& text, const std::string& what) {
  std::vector<double> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (item.empty() || used != item.size() || !std::isfinite(v)) {
      throw std::invalid_argument(what + ": '" + item + "' in '" + text +
                                  "' is not a number (expected comma-separated coefficients, "
                                  "descending powers of s)");
    }
    out.push_back(v);
  }
  if (out.empty() || text.back() == ',')
    throw std::invalid_argument(what + ": '" + text + "' has an empty coefficient");
  return out;
}

std::vector<double> poly_multiply(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> out(a.size() + b.size() - 1, 0.0);
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t j = 0; j < b.size(); ++j) out[i + j] += a[i] * b[j];
  }
  return out;
}

}  // namespace balancer
