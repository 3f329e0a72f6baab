#pragma once
// balancerd's exit summary: what one run did, as the JSON it prints on stdout and writes to
// --stats-json (scripts read its keys: scripts/sim-robot, scripts/soak, the tests). Set-up side,
// after the loop has ended.

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

#include "balancer/drivers/as5047p.hpp"
#include "balancer/drivers/j1939_imu_driver.hpp"
#include "balancer/drivers/socketcan_bus.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/rt/lockstep/sim_time_bus.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/realtime/cyclic.hpp"
#include "balancer/rt/recording/record_writer.hpp"
#include "balancer/rt/telemetry/mcap_record_thread.hpp"
#include "balancer/rt/telemetry/telemetry_publisher.hpp"

namespace balancer {

/// Everything of one run the summary reads; the optional parts are null when the run had none.
struct FinishedRun {
  const Config& config;
  double wall_s = 0.0;
  const ControlLoop& loop;
  const CyclicStats& timing;
  const SocketCanBus& bus;
  const As5047pEncoder& encoder;
  const J1939Imu& imu;
  const VescMotor& left;
  const VescMotor& right;
  bool started_disarmed = false;  ///< the latch was left by the run before
  const Recorder* recorder = nullptr;
  const RecordWriter* record_writer = nullptr;
  const McapRecordThread* mcap = nullptr;
  std::string mcap_file;
  const SimTimeBus* sim_bus = nullptr;  ///< a lockstep run
  std::uint64_t telemetry_waits = 0;    ///< cycles a lockstep run waited for the telemetry
  const TelemetryPublisher* publisher = nullptr;
};

[[nodiscard]] nlohmann::json exit_summary(const FinishedRun& r);

}  // namespace balancer
