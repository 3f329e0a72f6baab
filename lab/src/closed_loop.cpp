#include "balancer/lab/closed_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "balancer/control/control_input.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/estimation/state_estimator.hpp"
#include "balancer/sim/disturbance.hpp"
#include "balancer/sim/power_stage.hpp"
#include "balancer/sim/robot_model.hpp"
#include "balancer/sim/sensors.hpp"

namespace balancer {

RunOptions default_run_options(const SimulationSetup& c) {
  RunOptions o;
  o.plant = c.simulation.backlash_model;
  o.duration_s = c.simulation.duration_s;
  o.initial_tilt_rad = c.simulation.initial_tilt_rad;
  o.estimator_warmup_s = c.simulation.estimator_warmup_s;
  o.seed = c.simulation.seed;
  o.physics_rate_hz = c.simulation.physics_rate_hz;
  return o;
}

RunResult run_closed_loop(const SimulationSetup& c, Controller& controller, const RunOptions& o) {
  const RobotParams& plant = o.plant_robot ? *o.plant_robot : c.robot;
  const RobotModel model(plant, o.plant);
  SensorModel sensors(c.sensors, o.seed);
  const PowerStage power(c.power);
  const DisturbanceSequence pushes(c.simulation.disturbance, o.duration_s, o.seed);
  StateEstimator estimator(c.estimation);
  controller.reset();

  const double period = c.control.period_s;
  const double rate = o.physics_rate_hz > 0.0 ? o.physics_rate_hz : c.simulation.physics_rate_hz;
  const int substeps = static_cast<int>(std::lround(rate * period));
  const double h = period / substeps;
  const auto cycles = static_cast<std::size_t>(std::lround(o.duration_s / period));
  const double alpha = plant.half_gap_motor_rad();

  RunResult r;
  r.trace.reserve(cycles);
  RobotState s = model.rest_state(o.initial_tilt_rad);
  double applied_V = 0.0;
  // Warm-up: the robot is held (no motion, so the accelerometer sees gravity alone) while the
  // filters converge, as balancerd does before it arms the motors.
  const auto warmup = static_cast<std::size_t>(std::lround(o.estimator_warmup_s / period));
  for (std::size_t k = 0; k < warmup; ++k) {
    (void)estimator.update(sensors.sample(s, RobotAccelerations{}, plant), false);
  }
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < cycles; ++k) {
    const double t = static_cast<double>(k) * period;
    const double push = o.disturbances ? pushes.torque_Nm(t) : 0.0;
    const RobotAccelerations acc = model.accelerations(s, {applied_V, push});
    const Measurements meas = sensors.sample(s, acc, plant);
    const EstimatedState e = estimator.update(meas, k > 0);
    const ControlOutput out = controller.step(control_input(e));
    const double dither = o.gap_dither ? gap_dither_V(*o.gap_dither, t - o.gap_dither_from_s) : 0.0;
    applied_V = power.apply(out.voltage_V + dither);

    TraceSample ts;
    ts.t_s = t;
    ts.tilt_rad = s.tilt_rad;
    ts.tilt_rate_rad_s = s.tilt_rate_rad_s;
    ts.wheel_rad = s.wheel_rad;
    ts.wheel_rate_rad_s = s.wheel_rate_rad_s;
    ts.motor_rad = s.motor_rad;
    ts.gear_deflection_rad = model.gear_deflection_rad(s);
    ts.gap_open = o.plant == BacklashModelKind::kHysteresis ? s.contact_side == 0
                  : o.plant == BacklashModelKind::kSandwich ? std::abs(s.backlash_rad) < alpha
                                                            : false;
    ts.current_A = s.current_A;
    ts.disturbance_Nm = push;
    ts.meas_motor_rad = meas.motor_angle_rad;
    ts.meas_gyro_rad_s = meas.gyro_rad_s;
    ts.est_gyro_bias_rad_s = e.gyro_bias_rad_s;
    ts.est_wheel_rate_rad_s = e.wheel_rate_rad_s;
    ts.est_tilt_rad = e.tilt_rad;
    ts.est_tilt_rate_rad_s = e.tilt_rate_rad_s;
    ts.est_backlash_mode = e.backlash.backlash_mode;
    ts.est_backlash_rad = e.backlash.backlash_rad;
    ts.voltage_cmd_V = out.voltage_V;
    ts.dither_V = dither;
    ts.voltage_applied_V = applied_V;
    ts.backlash_weight = out.backlash_weight;
    ts.law = out.law;
    r.trace.push_back(ts);

    for (int j = 0; j < substeps; ++j) {
      const double tj = t + j * h;
      const GearContact contact =
          model.step(s, {applied_V, o.disturbances ? pushes.torque_Nm(tj) : 0.0}, h);
      if (contact.happened) {
        TraceSample& last = r.trace.back();
        ++last.gear_contacts;
        last.gear_contact_speed_rad_s =
            std::max(last.gear_contact_speed_rad_s, contact.speed_rad_s);
      }
    }
    if (std::abs(s.tilt_rad) > c.simulation.fall_tilt_rad) {
      r.fell = true;
      break;
    }
  }
  r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.simulated_s = static_cast<double>(r.trace.size()) * period;
  return r;
}

}  // namespace balancer
