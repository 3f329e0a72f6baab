#pragma once
// The devices section of a robot's file: what is on the robot's bus and SPI, and how each
// device's axes map to the model's. Read by balancerd; balancer-sim plays the same devices.

#include <cstdint>
#include <string>

namespace balancer {

struct DevicesConfig {
  std::string can_interface = "can0";
  double can_bitrate_bps = 1e6;
  // Motors: VESC CAN, commanded by duty = u / V_battery.
  std::uint8_t left_controller_id = 1;
  std::uint8_t right_controller_id = 2;
  int left_sign = 1;    ///< +1: positive duty drives the robot forward
  int right_sign = -1;  ///< mirrored mounting
  double motor_status_timeout_s = 0.1;
  double vesc_status1_hz = 100.0;  ///< the rates the VESCs are set to send (VESC Tool)
  double vesc_status4_hz = 10.0;   ///< STATUS_4: FET and motor temperatures
  double vesc_status5_hz = 10.0;
  double battery_min_V = 9.0;  ///< a driver's battery reading outside these is a fault
  double battery_max_V = 13.0;
  double fet_temp_max_C = 80.0;   ///< a driver's FETs hotter than this (STATUS_4) is a fault
  double fet_temp_min_C = -30.0;  ///< colder than this is a sensor gone wrong: a fault too
  std::uint8_t host_id = 254;     ///< balancerd's own id: the sender of its requests to the VESCs
  double fault_poll_hz = 10.0;    ///< each VESC asked for its fault code this often; no answer
                                  ///< for 3 periods is a fault
  // IMU: SAE J1939 ARI + ACCS.
  std::uint8_t imu_source_address = 0x80;
  std::uint8_t imu_rate_priority = 3;
  std::uint8_t imu_accel_priority = 2;
  double imu_rate_hz = 1000.0;
  double imu_timeout_s = 0.01;
  int imu_forward_sign = 1;     ///< model x (forward) = sign * longitudinal acceleration
  int imu_up_sign = 1;          ///< model z (up the body) = sign * vertical acceleration
  int imu_pitch_rate_sign = 1;  ///< tilt rate = sign * pitch rate
  // Encoder: AS5047P on the left motor's shaft.
  std::string encoder_spi = "spidev";  ///< spidev | socket
  std::string spidev_device = "/dev/spidev0.0";
  std::uint32_t spi_speed_hz = 4000000;
  std::uint8_t spi_bits_per_word = 8;
  std::string spi_socket_path = "/run/balancer/encoder.sock";
  int encoder_sign = 1;          ///< motor angle (model, motor side) = sign * encoder angle
  int encoder_max_failures = 3;  ///< consecutive failed reads before the encoder counts as stale
};

}  // namespace balancer
