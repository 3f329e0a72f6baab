// Sensor and power-stage models against values worked out from the parts' data.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "balancer/config/config.hpp"
#include "balancer/sim/power_stage.hpp"
#include "balancer/sim/sensors.hpp"

namespace balancer {
namespace {

TEST(Sensors, AtRestTheAccelerometerSeesGravityInBodyAxes) {
  RobotState s;
  s.tilt_rad = 0.3;
  const auto [fx, fz] = SensorModel::specific_force(s, RobotAccelerations{}, 0.05, 0.1, 9.81);
  EXPECT_NEAR(fx, -9.81 * std::sin(0.3), 1e-12);
  EXPECT_NEAR(fz, 9.81 * std::cos(0.3), 1e-12);
}

TEST(Sensors, ForwardAccelerationOfTheAxleReadsOnX) {
  RobotState s;  // upright
  RobotAccelerations a;
  a.wheel_rad_s2 = 20.0;  // r = 0.05 m -> 1 m/s^2 forward
  const auto [fx, fz] = SensorModel::specific_force(s, a, 0.05, 0.1, 9.81);
  EXPECT_NEAR(fx, 1.0, 1e-12);
  EXPECT_NEAR(fz, 9.81, 1e-12);
}

TEST(Sensors, QuantisationAndSaturationFollowThePartSteps) {
  EXPECT_DOUBLE_EQ(quantize(0.05, 0.0383, 19.62), 0.0383);  // ADXL345 3.9 mg steps
  EXPECT_DOUBLE_EQ(quantize(0.019, 0.0383, 19.62), 0.0);
  EXPECT_DOUBLE_EQ(quantize(30.0, 0.0383, 19.62), 19.62);  // +-2 g
}

TEST(Sensors, EncoderReportsWhole512thsOfATurn) {
  SensorParams p;
  p.accel_noise_std_mps2 = 0.0;
  p.gyro_noise_std_rad_s = 0.0;
  SensorModel m(p, 1);
  const RobotParams robot = load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml").robot;
  const double step = 2.0 * std::numbers::pi / 512.0;
  RobotState s;
  s.motor_rad = 10.5 * step;
  EXPECT_DOUBLE_EQ(m.sample(s, {}, robot).motor_angle_rad, 10.0 * step);
  s.motor_rad = -0.5 * step;
  EXPECT_DOUBLE_EQ(m.sample(s, {}, robot).motor_angle_rad, -step);
}

TEST(Sensors, NoiseHasTheConfiguredSpread) {
  SensorParams p;
  p.gyro_noise_std_rad_s = 0.05;  // well above the 0.0012 rad/s step
  SensorModel m(p, 9);
  const RobotParams robot = load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml").robot;
  double sum = 0.0, sq = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double g = m.sample(RobotState{}, {}, robot).gyro_rad_s;
    sum += g;
    sq += g * g;
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, 0.0, 0.002);
  EXPECT_NEAR(std::sqrt(sq / n - mean * mean), 0.05, 0.002);
}

TEST(PowerStage, DutyIsTheRequestOverTheAdcsBatteryQuantisedTo8Bits) {
  PowerStageParams p;  // 12 V, 8-bit PWM, 10-bit ADC over 15 V
  const PowerStage ps(p);
  // ADC: round(12/15*1023) = 818 codes -> 818/1023*15 = 11.99413 V.
  EXPECT_NEAR(ps.measured_battery_V(), 818.0 / 1023.0 * 15.0, 1e-12);
  // 6 V: duty 6/11.99413 = 0.500245 -> round(127.56) = 128 steps of 1/255 -> 6.02353 V.
  EXPECT_NEAR(ps.apply(6.0), 128.0 / 255.0 * 12.0, 1e-12);
  EXPECT_NEAR(ps.apply(-6.0), -128.0 / 255.0 * 12.0, 1e-12);
  EXPECT_DOUBLE_EQ(ps.apply(40.0), 12.0);
  EXPECT_DOUBLE_EQ(ps.apply(0.01), 0.0);  // below half a PWM step
}

}  // namespace
}  // namespace balancer
