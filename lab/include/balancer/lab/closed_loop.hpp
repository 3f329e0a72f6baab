#pragma once
// One closed-loop run, faster than real time: the nonlinear plant at the physics rate, sensors,
// estimator and controller at the control rate, exactly as the 1 kHz loop will call them.

#include <cstdint>
#include <optional>
#include <vector>

#include "balancer/config/simulation_file.hpp"
#include "balancer/control/controller.hpp"
#include "balancer/control/gap_dither.hpp"

namespace balancer {

/// One control period (sampled at its start).
struct TraceSample {
  double t_s = 0.0;
  // truth, from the model
  double tilt_rad = 0.0;
  double tilt_rate_rad_s = 0.0;
  double wheel_rad = 0.0;
  double wheel_rate_rad_s = 0.0;
  double motor_rad = 0.0;
  double gear_deflection_rad = 0.0;
  bool gap_open = false;  ///< the gear transmits no torque (true backlash)
  int gear_contacts = 0;  ///< the teeth met this many times during the period (GearContact)
  double gear_contact_speed_rad_s = 0.0;  ///< the fastest of them, motor side (0: none)
  double current_A = 0.0;
  double disturbance_Nm = 0.0;
  // what the loop saw and did
  double meas_motor_rad = 0.0;  ///< the raw encoder angle (quantised), motor side
  double meas_gyro_rad_s = 0.0;
  double est_gyro_bias_rad_s = 0.0;
  double est_wheel_rate_rad_s = 0.0;
  double est_tilt_rad = 0.0;
  double est_tilt_rate_rad_s = 0.0;
  bool est_backlash_mode = false;
  double est_backlash_rad = 0.0;
  double voltage_cmd_V = 0.0;
  double dither_V = 0.0;  ///< the gap routine's dither added to the command (RunOptions)
  double voltage_applied_V = 0.0;
  double backlash_weight = 0.0;
  ControlLaw law = ControlLaw::kLqr;
};

struct RunOptions {
  BacklashModelKind plant = BacklashModelKind::kSandwich;
  double duration_s = 10.0;
  double initial_tilt_rad = 0.1;
  double estimator_warmup_s = 1.0;  ///< held at the initial tilt, motors off, before t = 0
  std::uint64_t seed = 1;
  bool disturbances = true;
  double physics_rate_hz = 0.0;  ///< 0 = the configuration's
  /// The plant's robot, when it is not the one the controllers and estimators are designed on
  /// (a model mismatch); empty = the configuration's robot.
  std::optional<RobotParams> plant_robot;
  /// The gap identification routine's dither, added to the controller's command from
  /// gap_dither_from_s on (control/gap_dither.hpp); empty = none.
  std::optional<GapDither> gap_dither;
  double gap_dither_from_s = 1.0;
};

struct RunResult {
  std::vector<TraceSample> trace;
  bool fell = false;
  double wall_time_s = 0.0;
  double simulated_s = 0.0;
};

/// RunOptions from the configuration's simulation section.
[[nodiscard]] RunOptions default_run_options(const SimulationSetup& c);

/// Set-up allocates the trace; the loop itself allocates nothing. Stops early if the robot falls.
[[nodiscard]] RunResult run_closed_loop(const SimulationSetup& c, Controller& controller,
                                        const RunOptions& o);

}  // namespace balancer
