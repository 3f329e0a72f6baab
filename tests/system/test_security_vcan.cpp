// DDS Security end to end on vcan0, in lockstep: balancerd with its own identity (telemetry.
// security: dds, a keystore made here by scripts/make-keystore), started disarmed. Only the
// operator's arm makes it drive; what the others send is measured on the bus, where it must
// change nothing: every duty frame before the operator's arm is a stop.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "balancer/dds/dds.hpp"
#include "e2e_harness.hpp"

namespace {

using namespace std::chrono_literals;
using namespace balancer::e2e;

// balancer-echo --send arm as WHO (an enclave folder; "" for none), its stderr to ERR.
pid_t send_arm(const std::string& enclave, const std::string& err) {
  std::vector<std::string> argv = {"sh", "-c", ""};
  std::string cmd = std::string("exec taskset -c 0 ") + BALANCER_ECHO_EXE +
                    " --send arm --timeout 1200 --cyclone-config " + balancer::dds::kLoopbackConfig;
  if (!enclave.empty()) cmd += " --enclave " + enclave;
  argv[2] = cmd + " 2>" + err;
  return spawn(argv, "/dev/null");
}

TEST(Security, OnlyTheOperatorArmsASecuredRobotAsSeenOnTheBus) {
  RobotRun robot("e2e-security");
  const std::string dir = robot.dir();
  const std::string make = std::string(BALANCER_SOURCE_DIR) + "/scripts/make-keystore ";
  ASSERT_EQ(std::system((make + dir + "/fleet >/dev/null").c_str()), 0);
  ASSERT_EQ(std::system((make + dir + "/rogue >/dev/null").c_str()), 0);
  const auto enclave = [&](const std::string& store, const std::string& who) {
    return dir + "/" + store + "/enclaves/" + who;
  };
  const std::string overlay = dir + "/secured.yaml";
  std::ofstream(overlay) << "telemetry:\n  security: dds\n  enclave: "
                         << enclave("fleet", "balancerd")
                         << "\n  commands:\n    enabled: true\n    start_armed: false\n";
  DutyRecorder bus;
  ASSERT_TRUE(bus.ok());
  ASSERT_TRUE(robot.start_simulator(0.0, 1));
  robot.start_balancerd({"--config", overlay, "--controller", "lqr"});
  // balancerd is disarmed: stops every cycle. Wait for 2 s of them (simulated time).
  for (int i = 0; i < 60000 && bus.sync_period() < 2000; ++i) std::this_thread::sleep_for(20ms);
  ASSERT_GE(bus.sync_period(), 2000) << "the simulated robot never ran";

  // Without an identity, and with the operator's name under another CA: they look for
  // balancerd's command subscription until they are killed. The observer has no right to write
  // commands: its own participant refuses it the writer.
  const pid_t plain = send_arm("", dir + "/plain.err");
  const pid_t impostor = send_arm(enclave("rogue", "operator"), dir + "/impostor.err");
  const pid_t observer = send_arm(enclave("fleet", "observer"), dir + "/observer.err");
  EXPECT_EQ(wait_exit(observer), 2) << "an error, not a timeout";
  EXPECT_NE(read_file(dir + "/observer.err").find("Not Allowed By Security"), std::string::npos)
      << read_file(dir + "/observer.err");
  const std::int64_t before_operator = bus.sync_period();
  const auto start = std::chrono::steady_clock::now();
  const pid_t op = send_arm(enclave("fleet", "operator"), dir + "/operator.err");
  ASSERT_EQ(wait_exit(op), 0) << read_file(dir + "/operator.err");
  const auto operator_took = std::chrono::steady_clock::now() - start;
  std::cout << "the operator's command was matched, sent and acknowledged in "
            << std::chrono::duration_cast<std::chrono::milliseconds>(operator_took).count()
            << " ms (a figure, not asserted)\n";
  // The two had longer than the operator (who started after them) needed, and twice that again.
  std::this_thread::sleep_for(std::max<std::chrono::steady_clock::duration>(2 * operator_took, 5s));
  for (const auto& [pid, name] : {std::pair{plain, "plain"}, std::pair{impostor, "impostor"}}) {
    EXPECT_TRUE(still_running(pid))
        << name << " is still waiting for a subscription: " << read_file(dir + "/" + name + ".err");
    kill(pid, SIGKILL);
    wait_exit(pid);
  }
  // The arm: 1 s of warm-up (simulated), then the drive.
  for (int i = 0; i < 60000 && bus.nonzero() < 100; ++i) std::this_thread::sleep_for(20ms);
  ASSERT_GE(bus.nonzero(), 100u) << "the operator's arm never made it drive";
  kill(robot.balancerd(), SIGTERM);
  EXPECT_EQ(robot.wait_balancerd(), 0);
  robot.stop_simulator();
  std::this_thread::sleep_for(200ms);
  (void)bus.stop();
  EXPECT_EQ(bus.dropped(), 0u);

  // The period of the first drive, from the simulator's SYNC frames that open each period.
  std::int64_t period = -1, first_drive = -1;
  std::size_t stops = 0;
  for (const auto& x : bus.frames()) {
    if (const std::int64_t n = DutyRecorder::sync_of(x.f); n >= 0) period = n;
    if (!DutyRecorder::is_duty(x.f)) continue;
    if (DutyRecorder::raw_duty(x.f) != 0) {
      first_drive = period;
      break;
    }
    ++stops;
  }
  EXPECT_GT(first_drive, before_operator + 1000)
      << "nothing drove before the operator's arm and its 1 s of warm-up, whatever the others sent";
  EXPECT_GT(stops, 2u * 2000u) << "stops every cycle while disarmed";
  const auto r = read_json(dir + "/rt.json");
  EXPECT_EQ(r["telemetry"]["dds_security"], true) << r.dump(2);
  EXPECT_EQ(r["telemetry"]["commands_received"], 1) << "the operator's arm, and nothing else";
  EXPECT_EQ(r["telemetry"]["commands_rejected"], 0);
  EXPECT_FALSE(r["fell"].get<bool>());
}

}  // namespace
