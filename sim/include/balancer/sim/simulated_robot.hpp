#pragma once
// The robot's hardware as balancer-sim plays it: the lab's nonlinear model, driven by two
// simulated VESCs and read by the J1939 IMU and the AS5047P encoder, one control period per step.
// World time is a whole number of periods (the device schedules do not drift with rounding), so a
// run is the same for the same inputs whatever clock drives it: the wall clock, or a lockstep
// with the controller. Until a motor is first driven the robot is held at its initial tilt, as a
// person holding it would (or for good: a robot on a stand). The devices misbehave as the fault
// plan says (balancer-sim --fault).

#include <linux/can.h>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "balancer/drivers/devices_config.hpp"
#include "balancer/model/robot_params.hpp"
#include "balancer/sim/as5047p_server.hpp"
#include "balancer/sim/fault_plan.hpp"
#include "balancer/sim/power_stage.hpp"
#include "balancer/sim/robot_model.hpp"
#include "balancer/sim/sensors.hpp"
#include "balancer/sim/simulation_config.hpp"
#include "balancer/sim/vesc_model.hpp"

namespace balancer {

/// What the simulated hardware is made of: the robot's physics and wiring (its ids, rates and
/// signs), the control period it steps by, its power stage, its sensors and the run's settings.
/// Filled from a robot's file and a simulation file (config/: simulated_robot_params).
struct SimulatedRobotParams {
  RobotParams robot;
  DevicesConfig devices;
  double period_s = 0.001;
  PowerStageParams power;
  SensorParams sensors;
  SimulationConfig simulation;
};

/// A 50 ms push of torque_Nm on the body, at_s after the robot was released.
struct Push {
  double at_s = 0.0;
  double torque_Nm = 0.0;
};

/// How long the robot is held at its initial tilt: until a motor is first driven (released then,
/// to balance), or for the whole run whatever the motors do (on a stand, its wheels blocked: a
/// run on the wall clock that an emulator's stalls must not topple).
enum class Held { kUntilDriven, kAlways };

class SimulatedRobot {
 public:
  /// Set-up; throws what the model refuses.
  SimulatedRobot(const SimulatedRobotParams& c, double initial_tilt_rad, std::vector<Push> pushes,
                 std::uint64_t seed, FaultPlan faults = {}, Held held = Held::kUntilDriven);

  /// The most frames the devices send in one period: the IMU's two, each VESC's STATUS,
  /// STATUS_4, STATUS_5 and an answer, and one malformed frame of a fault.
  static constexpr std::size_t kMaxFrames = 11;

  /// A frame from the bus, taken at the current time. Returns a bit per VESC that took it as a
  /// duty command (1 left, 2 right; a broadcast both).
  unsigned on_frame(const can_frame& f) noexcept;
  /// The VESCs that would take the frame as a duty command (bits as on_frame), taking nothing.
  [[nodiscard]] unsigned addressed(const can_frame& f) const noexcept;
  /// One control period: the bridges apply what the VESCs hold (duty * battery, or released),
  /// the physics advances, the clock moves one period on.
  void step() noexcept;
  /// The frames the devices send at the current time: the IMU's at its rate, the VESCs' status
  /// at theirs and their answers to requests. Returns how many were written to out.
  std::size_t device_frames(std::span<can_frame, kMaxFrames> out) noexcept;
  /// The encoder's angle within the turn (0..16383), as the AS5047P reads it now.
  [[nodiscard]] std::uint16_t encoder_counts() const noexcept;
  /// What the encoder's data line does now.
  [[nodiscard]] EncoderLine encoder_line() const noexcept;

  [[nodiscard]] std::uint64_t period() const noexcept { return period_; }
  [[nodiscard]] std::int64_t time_ns() const noexcept;
  [[nodiscard]] double time_s() const noexcept { return time_ns() * 1e-9; }
  [[nodiscard]] const RobotState& state() const noexcept { return s_; }
  [[nodiscard]] double applied_V() const noexcept { return applied_V_; }
  [[nodiscard]] const VescModel& vesc(int i) const noexcept { return vescs_[i]; }
  /// When a motor was first driven and the robot let go; -1 while held.
  [[nodiscard]] double released_at_s() const noexcept { return released_at_s_; }
  [[nodiscard]] bool fell() const noexcept { return fell_; }
  /// Tilt peak to peak from 2 s after release (the truth, not an estimate).
  [[nodiscard]] double tilt_p2p_rad() const noexcept {
    return tilt_seen_ ? tilt_max_ - tilt_min_ : 0.0;
  }

 private:
  /// The battery now: the power stage's, or what an under-voltage fault sags it to.
  [[nodiscard]] double battery_V(std::int64_t t_ns) const noexcept;
  /// A malformed frame, one of five kinds in turn.
  [[nodiscard]] can_frame corrupt_frame() noexcept;

  const SimulatedRobotParams c_;
  FaultPlan faults_;
  Held held_;
  std::uint64_t corrupt_sent_ = 0;
  RobotModel model_;
  SensorModel sensors_;
  std::array<VescModel, 2> vescs_;
  std::vector<Push> pushes_;
  std::int64_t period_ns_;
  int substeps_;
  std::int64_t imu_period_ns_;
  std::int64_t next_imu_ns_ = 0;
  std::uint64_t period_ = 0;
  RobotState s_;
  RobotInput u_;
  double applied_V_ = 0.0;
  double released_at_s_ = -1.0;
  bool fell_ = false;
  bool tilt_seen_ = false;
  double tilt_min_ = 0.0;
  double tilt_max_ = 0.0;
};

}  // namespace balancer
