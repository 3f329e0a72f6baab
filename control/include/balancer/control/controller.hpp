#pragma once
// The one interface every balancing controller implements.

#include <cstdint>

namespace balancer {

/// The four LQR states as the load-side estimator sees them (estimation/load_observer.hpp).
struct LoadSideState {
  double tilt_rad = 0.0;
  double tilt_rate_rad_s = 0.0;
  double wheel_rad = 0.0;  ///< from the place to hold, as ControlInput::wheel_rad
  double wheel_rate_rad_s = 0.0;
};

/// What a controller sees each cycle: the estimated state and the backlash estimator's output.
struct ControlInput {
  double tilt_rad = 0.0;  ///< body pitch, positive leaning forward
  double tilt_rate_rad_s = 0.0;
  double wheel_rad = 0.0;  ///< wheel angle (distance / radius) from the place to hold
  double wheel_rate_rad_s = 0.0;
  bool backlash_mode = false;  ///< the gear is crossing its gap (sec. IV.D)
  double backlash_rad = 0.0;   ///< signed gap still to cross, motor side (eq. 9's theta_b)
  LoadSideState load;          ///< the same states from the load side of the gear
};

/// Which law produced the command.
enum class ControlLaw : std::uint8_t { kLqr, kPid, kBacklash, kBlended };

struct ControlOutput {
  double voltage_V = 0.0;  ///< armature voltage asked of each motor, already limited
  ControlLaw law = ControlLaw::kLqr;
  double backlash_weight = 0.0;  ///< share of the backlash law in the command, 0..1
};

/// A controller: parameters fixed at construction, state inside, one step per control period.
class Controller {
 public:
  virtual ~Controller() = default;
  /// Realtime: deterministic, noexcept, no allocation.
  virtual ControlOutput step(const ControlInput& in) noexcept = 0;
  /// Realtime: forget the internal state (integrators, filters).
  virtual void reset() noexcept = 0;
};

}  // namespace balancer
