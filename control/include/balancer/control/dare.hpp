#pragma once
// Discrete algebraic Riccati equation X = A'XA - A'XB (R + B'XB)^-1 B'XA + Q.

#include <Eigen/Dense>

namespace balancer {

struct DareSolution {
  Eigen::MatrixXd X;
  int iterations = 0;
  double relative_residual = 0.0;  ///< ||residual||_F / ||X||_F
};

/// Stabilising solution by the structured doubling algorithm (Chu, Fan, Lin, Wang 2004),
/// which converges quadratically and needs no eigenvector computation; valid for unstable A.
/// Set-up code (allocates). Throws std::invalid_argument on mismatched sizes, a non positive
/// definite R, or when the iteration does not converge (e.g. (A, B) not stabilisable).
[[nodiscard]] DareSolution solve_dare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                      const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R);

/// Residual matrix of the DARE for a candidate X (used to check any solution).
[[nodiscard]] Eigen::MatrixXd dare_residual(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                            const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                                            const Eigen::MatrixXd& X);

}  // namespace balancer
