#pragma once
// A reproducible sequence of pushes on the body: the same seed gives the same pushes, so every
// controller of a comparison meets the same disturbances.

#include <cstdint>
#include <vector>

namespace balancer {

struct DisturbanceParams {
  double first_push_s = 2.0;
  double mean_interval_s = 2.0;  ///< exponential gaps between pushes
  double torque_std_Nm = 0.5;    ///< Gaussian push torque
  double push_duration_s = 0.05;
};

class DisturbanceSequence {
 public:
  struct Push {
    double start_s;
    double torque_Nm;
  };
  /// Set-up (allocates the whole sequence). Throws on negative or zero parameters.
  DisturbanceSequence(const DisturbanceParams& p, double duration_s, std::uint64_t seed);
  /// Realtime. The torque at time t.
  [[nodiscard]] double torque_Nm(double t_s) const noexcept;
  [[nodiscard]] const std::vector<Push>& pushes() const noexcept { return pushes_; }

 private:
  double duration_s_;
  std::vector<Push> pushes_;
};

}  // namespace balancer
