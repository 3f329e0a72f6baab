// The load-side estimate: its momentum balance checked against the nonlinear model's own
// equations, and its wheel against the model's true wheel while the motor swings in the gap.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "balancer/config/simulation_file.hpp"
#include "balancer/control/control_input.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/control/lqr.hpp"
#include "balancer/estimation/load_observer.hpp"
#include "balancer/estimation/state_estimator.hpp"
#include "balancer/sim/disturbance.hpp"
#include "balancer/sim/power_stage.hpp"
#include "balancer/sim/robot_model.hpp"
#include "balancer/sim/sensors.hpp"

namespace balancer {
namespace {

SimulationSetup paper() {
  return load_simulation(BALANCER_CONFIG_DIR "/paper-robot.yaml");
}

double momentum(const AxleMomentumModel& m, const RobotState& s) {
  return axle_momentum(m, s.tilt_rad, s.tilt_rate_rad_s, s.wheel_rate_rad_s, s.motor_rate_rad_s);
}

// dH/dt of load_observer.hpp's balance, from the model's true state and the push.
double momentum_rate(const AxleMomentumModel& m, const RobotState& s, double push_Nm) {
  const double sn = std::sin(s.tilt_rad);
  return m.gravity_Nm * sn - m.coupling_kgm2 * sn * s.tilt_rate_rad_s * s.wheel_rate_rad_s +
         push_Nm;
}

// The motor driven by a +-6 V square wave (20 ms halves: the gear crosses its gap again and
// again, with impacts on the hysteresis plant) and the body pushed: through all of it the momentum
// changes only by gravity and the push, i.e. the gear's and the motor's torques cancel, as the
// observer assumes. The model integrates its Lagrange equations with their mass matrix; this
// test integrates the observer's balance with the trapezoid rule on the same states.
TEST(AxleMomentum, ChangesOnlyByGravityAndPushesWhateverTheMotorAndTheGearDo) {
  const RobotParams p = paper().robot;
  const AxleMomentumModel am = axle_momentum_model(p);
  const double h = 5e-5;
  for (const auto kind :
       {BacklashModelKind::kNone, BacklashModelKind::kHysteresis, BacklashModelKind::kSandwich}) {
    const RobotModel model(p, kind);
    RobotState s = model.rest_state(0.05);
    const double h0 = momentum(am, s);
    double integral = 0.0;
    double swing = 0.0;
    auto push = [](long i) { return i >= 4000 && i < 5000 ? 0.2 : 0.0; };
    for (long i = 0; i < 10000; ++i) {
      const double volts = (i / 400) % 2 == 0 ? 6.0 : -6.0;
      const double before = momentum_rate(am, s, push(i));
      model.step(s, {volts, push(i)}, h);
      integral += 0.5 * h * (before + momentum_rate(am, s, push(i)));
      swing = std::max(swing, std::abs(momentum(am, s) - h0));
    }
    ASSERT_GT(swing, 0.01) << to_string(kind) << ": the test moved the robot";
    EXPECT_NEAR(momentum(am, s) - h0, integral, 1e-4 * swing) << to_string(kind);
  }
}

// The part of a signal above about 10 Hz: what is left after a centred 51-sample (51 ms) mean.
std::vector<double> above_10hz(const std::vector<double>& x) {
  std::vector<double> out;
  for (std::size_t k = 25; k + 25 < x.size(); ++k) {
    double mean = 0.0;
    for (std::size_t j = k - 25; j <= k + 25; ++j) mean += x[j];
    out.push_back(x[k] - mean / 51.0);
  }
  return out;
}

double rms(const std::vector<double>& x) {
  double sum = 0.0;
  for (const double v : x) sum += v * v;
  return std::sqrt(sum / static_cast<double>(x.size()));
}

struct WheelErrors {
  std::vector<double> encoder;  ///< tilt + motor/Gr's wheel speed minus the truth, per cycle
  std::vector<double> load;     ///< the load observer's
};

// `kind` balanced for 20 s by the load-side controller with the pushes of the lab's runs: each
// estimate's wheel-speed error against the model's true wheel speed, after 2 s.
WheelErrors wheel_speed_errors(BacklashModelKind kind) {
  const SimulationSetup c = paper();
  const RobotModel model(c.robot, kind);
  SensorModel sensors(c.sensors, 1);
  const PowerStage power(c.power);
  const DisturbanceSequence pushes(c.simulation.disturbance, 20.0, 1);
  StateEstimator estimator(c.estimation);
  const auto law = make_controller(ControllerKind::kLoadLqr, c.robot, c.control);
  RobotState s = model.rest_state(0.05);
  double volts = 0.0;
  WheelErrors errors;
  for (int k = 0; k < 20000; ++k) {
    const double t = k * 1e-3;
    const RobotAccelerations a = model.accelerations(s, {volts, pushes.torque_Nm(t)});
    const EstimatedState e = estimator.update(sensors.sample(s, a, c.robot), k > 0);
    volts = power.apply(law->step(control_input(e)).voltage_V);
    if (k >= 2000) {
      errors.encoder.push_back(e.wheel_rate_rad_s - s.wheel_rate_rad_s);
      errors.load.push_back(e.load.wheel_rate_rad_s - s.wheel_rate_rad_s);
    }
    for (int j = 0; j < 20; ++j) model.step(s, {volts, pushes.torque_Nm(t + j * 5e-5)}, 5e-5);
  }
  return errors;
}

// What the observer is for, on the sandwich plant: in contact the rotor rings on the shaft (and
// it crosses the gap at every torque reversal), and the encoder's wheel speed carries that fast
// swing; the observer's does not. It is not the better estimate below 10 Hz: it does not see the
// pushes and follows the encoder's momentum at only 1 rad/s, so its whole error is the larger one
// (printed). Nor on the hysteresis plant under this controller, whose slow gap crossings leave the
// encoder's fast error below the gyro noise the observer carries (0.0066 rad/s times
// a_p/a_w = 18.5: 0.12 rad/s). The LQR's wheel terms are weak against its tilt terms; what
// they must not get is the rotor's own motion.
TEST(LoadObserver, KeepsTheShaftsRingingOutOfTheWheelSpeed) {
  const WheelErrors e = wheel_speed_errors(BacklashModelKind::kSandwich);
  const double encoder_fast = rms(above_10hz(e.encoder));
  const double load_fast = rms(above_10hz(e.load));
  std::cerr << "wheel-speed error rms above ~10 Hz: encoder " << encoder_fast
            << " rad/s, load observer " << load_fast << "; in all: encoder " << rms(e.encoder)
            << ", load observer " << rms(e.load) << '\n';
  EXPECT_LT(load_fast, 0.5 * encoder_fast);
}

// Held at 0.1 rad and not driven (the warm-up): the hands that hold it are a torque the
// momentum balance does not know, so an observer that integrated gravity regardless ran its wheel
// speed to 17 rad/s in 1.4 s (the first version did, in the lab's warm-up). With `driving` false
// the wheel speed stays what the held robot's is, about nothing (within the gyro's noise, which
// reaches it times a_p/a_w = 18.5: peaks of 0.4 rad/s), while someone turns the wheel back and
// forth by hand at 0.2 rad/s of motor speed (0.011 rad/s of wheel).
TEST(LoadObserver, HeldAndNotDrivenItDoesNotIntegrateGravity) {
  const SimulationSetup c = paper();
  SensorModel sensors(c.sensors, 1);
  const RobotModel model(c.robot, BacklashModelKind::kSandwich);
  LoadObserver observer(c.estimation.load);
  RobotState s = model.rest_state(0.1);
  double fastest = 0.0;
  for (int k = 0; k < 3000; ++k) {
    s.motor_rad = 0.1 * std::sin(k * 0.002);
    const double motor_rate = 0.1 * 2.0 * std::cos(k * 0.002);
    const Measurements m = sensors.sample(s, RobotAccelerations{}, c.robot);
    const LoadEstimate e = observer.update(m.accel_x_mps2, m.accel_z_mps2, m.gyro_rad_s,
                                           s.motor_rad, motor_rate, false);
    if (k >= 500) fastest = std::max(fastest, std::abs(e.wheel_rate_rad_s));
  }
  EXPECT_LT(fastest, 1.0);
}

TEST(LoadObserver, RejectsBandwidthsItCannotIntegrate) {
  LoadObserverParams p = paper().estimation.load;
  p.momentum_bandwidth_rad_s = 0.6 / p.period_s;
  EXPECT_THROW(LoadObserver{p}, std::invalid_argument);
  p = paper().estimation.load;
  p.wheel_bandwidth_rad_s = 0.0;
  EXPECT_THROW(LoadObserver{p}, std::invalid_argument);
}

}  // namespace
}  // namespace balancer
