// Every telemetry and command type through Cyclone DDS and back, on loopback, in one process:
// writer and reader on the project's topics and QoS; each field compared.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <thread>

#include "balancer/dds/dds.hpp"

namespace balancer::dds {
namespace {

using namespace std::chrono_literals;

class DdsRoundTrip : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { use_config_file(kLoopbackConfig); }
  // A domain of its own per test process, so parallel test runs do not meet.
  Participant participant{static_cast<int>(100 + getpid() % 100)};
};

template <typename T>
T round_trip(const Participant& p, const dds_topic_descriptor_t* type, const char* topic,
             const Qos& q, const T& in) {
  Writer<T> w(p, type, topic, q);
  Reader<T> r(p, type, topic, q);
  EXPECT_TRUE(w.wait_for_match(5s));
  EXPECT_TRUE(w.write(in));
  T out{};
  for (int i = 0; i < 500; ++i) {
    if (r.take(std::span<T>(&out, 1)) == 1) return out;
    std::this_thread::sleep_for(10ms);
  }
  ADD_FAILURE() << "no sample on " << topic;
  return out;
}

TEST_F(DdsRoundTrip, State) {
  balancer_msg_dds__State_ s{};
  s.stamp_ns = 123456789012345;
  s.sequence_number = 42;
  s.tilt_rad = -0.0123;
  s.tilt_rate_rad_s = 0.5;
  s.wheel_rad = 3.25;
  s.wheel_rate_rad_s = -1.5;
  s.motor_rad = 58.5;
  s.backlash_mode = true;
  s.backlash_rad = -0.183;
  s.tilt_weight = 0.75;
  s.controller = 3;
  s.law = 2;
  s.loop_state = 2;
  s.voltage_cmd_v = 6.5;
  s.duty_left = 0.54;
  s.duty_right = -0.54;
  s.current_left_a = 1.25;
  s.current_right_a = -1.0;
  s.battery_v = 12.1;
  const auto r = round_trip(participant, &balancer_msg_dds__State__desc, kStateTopic, kStateQos, s);
  EXPECT_EQ(r.stamp_ns, s.stamp_ns);
  EXPECT_EQ(r.sequence_number, 42u);
  EXPECT_EQ(r.tilt_rad, -0.0123);
  EXPECT_EQ(r.tilt_rate_rad_s, 0.5);
  EXPECT_EQ(r.wheel_rad, 3.25);
  EXPECT_EQ(r.wheel_rate_rad_s, -1.5);
  EXPECT_EQ(r.motor_rad, 58.5);
  EXPECT_TRUE(r.backlash_mode);
  EXPECT_EQ(r.backlash_rad, -0.183);
  EXPECT_EQ(r.tilt_weight, 0.75);
  EXPECT_EQ(r.controller, 3);
  EXPECT_EQ(r.law, 2);
  EXPECT_EQ(r.loop_state, 2);
  EXPECT_EQ(r.voltage_cmd_v, 6.5);
  EXPECT_EQ(r.duty_left, 0.54);
  EXPECT_EQ(r.duty_right, -0.54);
  EXPECT_EQ(r.current_left_a, 1.25);
  EXPECT_EQ(r.current_right_a, -1.0);
  EXPECT_EQ(r.battery_v, 12.1);
}

TEST_F(DdsRoundTrip, Diagnostics) {
  balancer_msg_dds__Diagnostics_ d{};
  d.stamp_ns = 7;
  d.sequence_number = 9;
  d.loop_state = 3;
  d.cycles = 100000;
  d.overruns = 12;
  d.rate_hz = 999.5;
  d.latency_p50_us = 30;
  d.latency_p99_us = 120;
  d.latency_max_us = 900.5;
  d.compute_p50_us = 2;
  d.compute_p99_us = 9;
  d.compute_max_us = 40.25;
  d.imu_age_s = 0.0008;
  d.left_status_age_s = 0.01;
  d.right_status_age_s = 0.02;
  d.encoder_failures = 1;
  d.encoder_parity_errors = 5;
  d.can_rx_frames = 1u << 20;
  d.can_tx_frames = 1u << 19;
  d.can_kernel_drops = 3;
  d.can_tx_enobufs = 4;
  d.can_error_frames = 6;
  d.can_error_level = 2;
  d.bus_load = 0.595;
  d.state_samples_dropped = 11;
  d.log_records_dropped = 13;
  d.record_dropped = 23;
  d.mcap_lost = 29;
  d.encoder_stuck_replies = 17;
  d.dds_write_failures = 19;
  d.right_fault_code = 21;
  d.left_fet_temp_c = 81.5;
  d.fault_causes = 1u << 13;
  const auto r = round_trip(participant, &balancer_msg_dds__Diagnostics__desc, kDiagnosticsTopic,
                            kDiagnosticsQos, d);
  EXPECT_EQ(std::memcmp(&r, &d, sizeof d), 0) << "some field of Diagnostics_ did not survive";
  EXPECT_EQ(r.bus_load, 0.595);
  EXPECT_EQ(r.can_error_level, 2);
  EXPECT_EQ(r.log_records_dropped, 13u);
  EXPECT_EQ(r.record_dropped, 23u);
  EXPECT_EQ(r.mcap_lost, 29u);
  EXPECT_EQ(r.encoder_stuck_replies, 17u);
  EXPECT_EQ(r.dds_write_failures, 19u);
  EXPECT_EQ(r.right_fault_code, 21);
  EXPECT_EQ(r.left_fet_temp_c, 81.5);
  EXPECT_EQ(r.fault_causes, 1u << 13);
}

TEST_F(DdsRoundTrip, EventWithItsBoundedText) {
  balancer_msg_dds__Event_ e{};
  e.stamp_ns = 5;
  e.sequence_number = 1;
  e.kind = 4;
  e.value = -2;
  e.measure = 0.81;
  std::strncpy(e.text, "fell: tilt 0.810 rad; motors stopped", sizeof e.text - 1);
  const auto r =
      round_trip(participant, &balancer_msg_dds__Event__desc, kEventsTopic, kEventsQos, e);
  EXPECT_EQ(r.kind, 4);
  EXPECT_EQ(r.value, -2);
  EXPECT_EQ(r.measure, 0.81);
  EXPECT_STREQ(r.text, "fell: tilt 0.810 rad; motors stopped");
}

TEST_F(DdsRoundTrip, Command) {
  balancer_msg_dds__Command_ c{};
  c.sequence_number = 77;
  c.command = 3;
  std::strncpy(c.controller, "weighted", sizeof c.controller - 1);
  const auto r =
      round_trip(participant, &balancer_msg_dds__Command__desc, kCommandTopic, kCommandQos, c);
  EXPECT_EQ(r.sequence_number, 77u);
  EXPECT_EQ(r.command, 3);
  EXPECT_STREQ(r.controller, "weighted");
}

TEST_F(DdsRoundTrip, DiagnosticsAreKeptForALateSubscriber) {
  Writer<balancer_msg_dds__Diagnostics_> w(participant, &balancer_msg_dds__Diagnostics__desc,
                                           kDiagnosticsTopic, kDiagnosticsQos);
  balancer_msg_dds__Diagnostics_ d{};
  d.sequence_number = 99;
  ASSERT_TRUE(w.write(d));
  // The reader appears after the sample was written: transient-local durability delivers it.
  Reader<balancer_msg_dds__Diagnostics_> r(participant, &balancer_msg_dds__Diagnostics__desc,
                                           kDiagnosticsTopic, kDiagnosticsQos);
  balancer_msg_dds__Diagnostics_ got{};
  bool seen = false;
  for (int i = 0; i < 300 && !seen; ++i) {
    seen = r.take(std::span(&got, 1)) == 1;
    if (!seen) std::this_thread::sleep_for(10ms);
  }
  ASSERT_TRUE(seen);
  EXPECT_EQ(got.sequence_number, 99u);
}

TEST(Dds, AMissingConfigFileIsNamed) {
  try {
    use_config_file("/nonexistent/cyclone.xml");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cyclone.xml"), std::string::npos);
  }
}

}  // namespace
}  // namespace balancer::dds
