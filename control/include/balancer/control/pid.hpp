#pragma once
// PID with a filtered derivative, back-calculation anti-windup and output limits: the paper's
// benchmark controller (sec. V) and the servo loops of the ball-screw study.

#include "balancer/control/controller.hpp"

namespace balancer {

struct PidParams {
  double kp = 0.0;
  double ki = 0.0;                   ///< 1/s
  double kd = 0.0;                   ///< s
  double derivative_filter_s = 0.0;  ///< Tf of kd*s/(Tf*s + 1); 0 = unfiltered difference
  double output_min = -1.0;
  double output_max = 1.0;
  double antiwindup_tracking_s = 0.0;  ///< Tt of back-calculation; 0 = sqrt(Ti*Td) or Ti
  double period_s = 0.001;
  /// Set-point weights of step_weighted: P acts on b r - y, D on c r - y, I always on r - y.
  /// b = c = 1 is the error form (seed 001, eq. 1); b = c = 0 the seed's eq. 4 (P and D on the
  /// measurement only: no kick on a setpoint step). They do not change the loop's stability.
  double setpoint_weight_p = 1.0;
  double setpoint_weight_d = 1.0;
};

/// Discrete PID on an error signal. Derivative: backward Euler of kd*s/(Tf*s+1).
/// Anti-windup: the integrator is pulled back by (u_limited - u_unlimited)/Tt.
class Pid {
 public:
  explicit Pid(const PidParams& p);  ///< throws std::invalid_argument on inconsistent params
  /// Realtime. Returns the limited output of kp*e + I + D + feedforward; the anti-windup sees
  /// the whole sum, so a feedforward that saturates the output also stops the integrator.
  double step(double error, double feedforward = 0.0) noexcept;
  /// Realtime. The two-degree-of-freedom form with the set-point weights of the parameters.
  double step_weighted(double setpoint, double measurement) noexcept;
  void reset() noexcept;
  [[nodiscard]] double integral() const noexcept { return integral_; }
  [[nodiscard]] const PidParams& params() const noexcept { return p_; }

 private:
  PidParams p_;
  double tracking_s_;
  double integral_ = 0.0;
  double derivative_ = 0.0;
  double previous_error_ = 0.0;  ///< of the derivative's input
  bool first_ = true;
  [[nodiscard]] double update(double p_error, double i_error, double d_error,
                              double feedforward) noexcept;
};

/// Balancing PID on the tilt: voltage = PID(tilt) + k_w * wheel_rate + k_x * wheel.
/// With k_w = 0 it is the pure tilt PID, which cannot hold the wheel speed: any bias of the tilt
/// estimate makes the robot accelerate until the motors saturate and it falls. The proportional
/// wheel-rate term (no derivative of it: that would close an algebraic loop through the wheel
/// acceleration) bounds the speed, but not the place: the robot wanders, and a wandering robot
/// accelerates, which biases the accelerometer's tilt further (in the lab it fell in every 30 s
/// run, at about 15 s). The wheel-position term holds the place, as the LQR's does.
class TiltPidController final : public Controller {
 public:
  TiltPidController(const PidParams& p, double wheel_rate_gain_V_s_per_rad,
                    double wheel_gain_V_per_rad)
      : pid_(p), kw_(wheel_rate_gain_V_s_per_rad), kx_(wheel_gain_V_per_rad) {}
  ControlOutput step(const ControlInput& in) noexcept override {
    return {pid_.step(in.tilt_rad, kw_ * in.wheel_rate_rad_s + kx_ * in.wheel_rad),
            ControlLaw::kPid, 0.0};
  }
  void reset() noexcept override { pid_.reset(); }

 private:
  Pid pid_;
  double kw_;
  double kx_;
};

}  // namespace balancer
