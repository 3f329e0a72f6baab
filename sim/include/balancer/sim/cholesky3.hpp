#pragma once
// M x = b for a symmetric positive definite 3x3 M (the robot's mass matrix), by Cholesky, written
// out: the operations of Eigen's LLT (its unblocked factorisation, then its unrolled forward and
// back substitutions), in the same order, so that every result is Eigen's to the bit (a test
// compares them) at a fraction of the cost: Eigen's LLT was 45 % of a lab run (callgrind).

#include <Eigen/Core>
#include <cmath>

namespace balancer {

class Cholesky3 {
 public:
  /// Reads M's lower triangle, as Eigen's LLT does.
  explicit Cholesky3(const Eigen::Matrix3d& m) noexcept
      : l00_(std::sqrt(m(0, 0))),
        l10_(m(1, 0) / l00_),
        l20_(m(2, 0) / l00_),
        l11_(std::sqrt(m(1, 1) - l10_ * l10_)),
        l21_((m(2, 1) - l20_ * l10_) / l11_),
        l22_(std::sqrt(m(2, 2) - (l20_ * l20_ + l21_ * l21_))) {}

  [[nodiscard]] Eigen::Vector3d solve(const Eigen::Vector3d& b) const noexcept {
    const double y0 = b[0] / l00_;  // L y = b
    const double y1 = (b[1] - l10_ * y0) / l11_;
    const double y2 = (b[2] - (l20_ * y0 + l21_ * y1)) / l22_;
    const double x2 = y2 / l22_;  // L^T x = y
    const double x1 = (y1 - l21_ * x2) / l11_;
    const double x0 = (y0 - (l10_ * x1 + l20_ * x2)) / l00_;
    return {x0, x1, x2};
  }

 private:
  double l00_, l10_, l20_, l11_, l21_, l22_;
};

}  // namespace balancer
