#include "balancer/control/switching.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace balancer {

BacklashController::BacklashController(double u_max_V, double theta_b_max_rad) {
  if (!(u_max_V > 0.0) || !(theta_b_max_rad > 0.0)) {
    throw std::invalid_argument("BacklashController: u_max and theta_b_max (2*alpha) must be > 0");
  }
  kp_ = u_max_V / theta_b_max_rad;  // eq. 10
}

TiltWeighting::TiltWeighting(double hb_rad, double mb_rad) : hb_(hb_rad), mb_(mb_rad) {
  if (!(hb_rad >= 0.0 && hb_rad < mb_rad)) {
    throw std::invalid_argument(
        "TiltWeighting: need 0 <= Hb < Mb (paper: Hb = 0.17, Mb = 0.6 rad)");
  }
}

double TiltWeighting::weight(double tilt_rad) const noexcept {
  const double a = std::abs(tilt_rad);
  if (a <= hb_) return 1.0;
  if (a >= mb_) return 0.0;
  return (mb_ - a) / (mb_ - hb_);
}

SwitchingController::SwitchingController(const LqrController& lqr,
                                         const BacklashController& backlash, double voltage_limit_V)
    : lqr_(lqr),
      backlash_(backlash),
      weighting_(0.0, 1.0),
      weighted_(false),
      limit_V_(voltage_limit_V) {}

SwitchingController::SwitchingController(const LqrController& lqr,
                                         const BacklashController& backlash,
                                         const TiltWeighting& weighting, double voltage_limit_V)
    : lqr_(lqr),
      backlash_(backlash),
      weighting_(weighting),
      weighted_(true),
      limit_V_(voltage_limit_V) {}

ControlOutput SwitchingController::step(const ControlInput& in) noexcept {
  const double u_lqr = lqr_.raw_voltage(in);
  if (!in.backlash_mode) {
    return {std::clamp(u_lqr, -limit_V_, limit_V_), ControlLaw::kLqr, 0.0};
  }
  const double w = weighted_ ? weighting_.weight(in.tilt_rad) : 1.0;
  const double u = w * backlash_.voltage(in.backlash_rad) + (1.0 - w) * u_lqr;
  const ControlLaw law =
      w >= 1.0 ? ControlLaw::kBacklash : (w <= 0.0 ? ControlLaw::kLqr : ControlLaw::kBlended);
  return {std::clamp(u, -limit_V_, limit_V_), law, w};
}

}  // namespace balancer
