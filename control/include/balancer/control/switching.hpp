#pragma once
// The backlash-aware hybrid controllers (sec. IV.B, IV.C, IV.E).

#include "balancer/control/controller.hpp"
#include "balancer/control/lqr.hpp"

namespace balancer {

/// Proportional backlash controller, eq. 9-10: u = Kp * theta_b with Kp = u_max / theta_b_max.
class BacklashController {
 public:
  /// theta_b_max is the largest gap estimate, 2*alpha (motor side). Throws on non-positive values.
  BacklashController(double u_max_V, double theta_b_max_rad);
  /// Realtime.
  [[nodiscard]] double voltage(double backlash_rad) const noexcept { return kp_ * backlash_rad; }
  [[nodiscard]] double gain_V_per_rad() const noexcept { return kp_; }

 private:
  double kp_;
};

/// Tilt weighting of the backlash law, eq. 11. The paper's Cb is 2*alpha below Hb, 0 above Mb
/// and f(theta_p) = Cw*theta_p between: a straight line. We write it as a share w = Cb/(2*alpha):
///   w = 1 for |tilt| <= Hb,  w = (Mb - |tilt|)/(Mb - Hb) between,  w = 0 for |tilt| >= Mb,
/// the only straight line that makes Cb continuous at both critical angles.
class TiltWeighting {
 public:
  TiltWeighting(double hb_rad, double mb_rad);  ///< throws unless 0 <= Hb < Mb
  [[nodiscard]] double weight(double tilt_rad) const noexcept;

 private:
  double hb_;
  double mb_;
};

/// Switching controller (fig. 7): LQR in contact mode, the backlash law in backlash mode.
/// With a weighting (sec. IV.E), in backlash mode u = w*u_backlash + (1 - w)*u_lqr, w = eq. 11.
class SwitchingController final : public Controller {
 public:
  SwitchingController(const LqrController& lqr, const BacklashController& backlash,
                      double voltage_limit_V);
  SwitchingController(const LqrController& lqr, const BacklashController& backlash,
                      const TiltWeighting& weighting, double voltage_limit_V);
  ControlOutput step(const ControlInput& in) noexcept override;
  void reset() noexcept override {}

 private:
  LqrController lqr_;
  BacklashController backlash_;
  TiltWeighting weighting_;
  bool weighted_;
  double limit_V_;
};

}  // namespace balancer
