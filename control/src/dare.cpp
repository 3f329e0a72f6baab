#include "balancer/control/dare.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <stdexcept>
#include <string>

namespace balancer {

Eigen::MatrixXd dare_residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                              const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                              const Eigen::MatrixXd& X) {
  const Eigen::MatrixXd bx = B.transpose() * X;
  const Eigen::MatrixXd s = R + bx * B;
  return A.transpose() * X * A - A.transpose() * bx.transpose() * s.ldlt().solve(bx * A) + Q - X;
}

DareSolution solve_dare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                        const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R) {
  const auto n = A.rows();
  if (A.cols() != n || B.rows() != n || Q.rows() != n || Q.cols() != n || R.rows() != B.cols() ||
      R.cols() != B.cols()) {
    throw std::invalid_argument(
        "solve_dare: sizes do not match (A n x n, B n x m, Q n x n, R m x m)");
  }
  Eigen::LLT<Eigen::MatrixXd> r_llt(R);
  if (r_llt.info() != Eigen::Success) {
    throw std::invalid_argument("solve_dare: R must be symmetric positive definite");
  }
  // SDA: A0 = A, G0 = B R^-1 B', H0 = Q;  W = I + G H;
  // A+ = A W^-1 A,  G+ = G + A W^-1 G A',  H+ = H + A' H W^-1 A;  H -> X.
  Eigen::MatrixXd a = A;
  Eigen::MatrixXd g = B * r_llt.solve(B.transpose());
  Eigen::MatrixXd h = Q;
  const Eigen::MatrixXd eye = Eigen::MatrixXd::Identity(n, n);
  constexpr int kMaxIterations = 100;
  for (int k = 1; k <= kMaxIterations; ++k) {
    const Eigen::PartialPivLU<Eigen::MatrixXd> w(eye + g * h);
    const Eigen::MatrixXd w_inv_a = w.solve(a);
    const Eigen::MatrixXd w_inv_g_at = w.solve(g * a.transpose());
    const Eigen::MatrixXd h_next = h + a.transpose() * h * w_inv_a;
    g = g + a * w_inv_g_at;
    a = a * w_inv_a;
    const double change = (h_next - h).norm();
    h = h_next;
    if (!h.allFinite()) break;
    if (change <= 1e-14 * h.norm()) {
      DareSolution sol;
      sol.X = 0.5 * (h + h.transpose());
      sol.iterations = k;
      sol.relative_residual = dare_residual(A, B, Q, R, sol.X).norm() / sol.X.norm();
      // The iteration can settle on a non-stabilising solution when an unstable mode is not
      // controllable; only the stabilising one is the LQR's.
      const Eigen::MatrixXd bx = B.transpose() * sol.X;
      const Eigen::MatrixXd gain = (R + bx * B).ldlt().solve(bx * A);
      const double radius = (A - B * gain).eigenvalues().cwiseAbs().maxCoeff();
      if (!(radius < 1.0) || !(sol.relative_residual < 1e-8)) {
        throw std::invalid_argument(
            "solve_dare: no stabilising solution (closed-loop spectral radius " +
            std::to_string(radius) + "); check that (A, B) is stabilisable");
      }
      return sol;
    }
  }
  throw std::invalid_argument(
      "solve_dare: the doubling iteration did not converge in " + std::to_string(kMaxIterations) +
      " steps; check that (A, B) is stabilisable and (A, Q^1/2) detectable");
}

}  // namespace balancer
