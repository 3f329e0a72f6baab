// End to end on vcan0 (label "vcan", through scripts/with-vcan): balancer-sim plays the robot,
// the very balancerd binary balances it, in lockstep (balancer-sim --lockstep, balancerd
// --sim-time): the world steps when balancerd has answered each period, so what these tests
// assert is the controller's behaviour, never the emulator's speed. A plain CAN_RAW socket of the
// test (not the project's code) records every duty frame on the bus.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <iostream>
#include <thread>

#include "balancer/dds/dds.hpp"
#include "e2e_harness.hpp"

namespace {

using namespace std::chrono_literals;
using namespace balancer::e2e;

TEST(EndToEnd, WeightedSwitchingBalancesTheSimulatedRobotFor20s) {
  RobotRun robot("e2e");
  DutyRecorder bus;
  ASSERT_TRUE(bus.ok());
  ASSERT_TRUE(robot.start_simulator(22.0, 1)) << "balancer-sim did not create its socket";
  robot.start_balancerd({"--controller", "weighted", "--duration", "22"});
  EXPECT_EQ(robot.wait_balancerd(), 0) << "balancerd ends by itself after 22 s of world time";
  EXPECT_EQ(robot.wait_simulator(), 0) << "and so does balancer-sim";
  std::this_thread::sleep_for(200ms);
  const auto duties = bus.stop();
  const auto r = read_json(robot.dir() + "/rt.json");
  const auto s = read_json(robot.dir() + "/sim.json");
  std::cerr << "22 s of world time in " << s["wall_s"] << " s of wall time\n";

  EXPECT_EQ(r["state"], "balancing") << r.dump(2);
  EXPECT_FALSE(r["fell"].get<bool>());
  EXPECT_EQ(r["cycles"], 22000) << "one cycle per simulated period";
  // Fresh from period 1 (the simulator's first device frames), 1 s of warm-up (rt.estimator_
  // warmup_s), then a drive every period to the end: a count of simulated time, not of speed.
  EXPECT_EQ(r["balancing_cycles"], 22000 - 1 - 1000 - 1);
  EXPECT_EQ(r["lockstep"]["periods_skipped"], 0) << r["lockstep"].dump();
  EXPECT_EQ(r["can"]["kernel_drops"], 0) << r["can"].dump();
  EXPECT_FALSE(s["fell"].get<bool>()) << s.dump(2);  // the model's own truth
  EXPECT_EQ(s["missed_periods"], 0) << "every period was answered";
  EXPECT_EQ(s["periods"], 22000);
  EXPECT_DOUBLE_EQ(s["released_at_s"].get<double>(), 1.002) << "the first drive, at period 1002";
  // It sways (docs/results.md: the weighting barely acts on this model), but stays well up:
  // the truth's tilt, every period, within 0.3 rad (it falls at 1.0; balancerd stops at 0.8).
  const auto truth = read_csv(robot.dir() + "/truth.csv");
  ASSERT_EQ(truth.at("tilt_rad").size(), 22001u) << "periods 0 to 22000";
  double worst = 0.0;
  for (const double tilt : truth.at("tilt_rad")) worst = std::max(worst, std::abs(tilt));
  EXPECT_LT(worst, 0.3);
  EXPECT_EQ(s["vesc_commands"][0], 22000);
  EXPECT_EQ(s["vesc_commands"][1], 22000);

  EXPECT_EQ(bus.dropped(), 0u) << "the test's own record of the bus is complete";
  expect_a_command_pair_per_cycle(duties, 22000);
  std::size_t first_drive = 0;
  while (first_drive < duties.size() && duties[first_drive].raw == 0) ++first_drive;
  EXPECT_EQ(first_drive, 2 * 1002u) << "zero duty until balancing begins";
}

// This project's backlash controller, the same binaries, on the bus: balancer-sim's sandwich
// plant, where the paper's LQR drives near bang-bang duty (docs/results.md), balanced with a
// smooth one. Measured from the duty frames the test's own socket recorded.
TEST(EndToEnd, LoadLqrBalancesWithASmoothDutyOnTheBus) {
  RobotRun robot("e2e-load-lqr");
  DutyRecorder bus;
  ASSERT_TRUE(bus.ok());
  ASSERT_TRUE(robot.start_simulator(12.0, 1, {"--push", "3:0.3", "--push", "7:-0.3"}))
      << "balancer-sim did not create its socket";
  robot.start_balancerd({"--controller", "load-lqr", "--duration", "12"});
  EXPECT_EQ(robot.wait_balancerd(), 0);
  EXPECT_EQ(robot.wait_simulator(), 0);
  std::this_thread::sleep_for(200ms);
  const auto duties = bus.stop();
  const auto r = read_json(robot.dir() + "/rt.json");
  const auto s = read_json(robot.dir() + "/sim.json");
  EXPECT_EQ(r["state"], "balancing") << r.dump(2);
  EXPECT_EQ(r["controller"], "load-lqr");
  EXPECT_FALSE(s["fell"].get<bool>()) << s.dump(2);
  EXPECT_EQ(bus.dropped(), 0u);
  expect_a_command_pair_per_cycle(duties, 12000);
  const auto truth = read_csv(robot.dir() + "/truth.csv");
  double worst = 0.0;
  for (const double tilt : truth.at("tilt_rad")) worst = std::max(worst, std::abs(tilt));
  EXPECT_LT(worst, 0.12) << "from 0.05 rad, through two pushes of 0.3 Nm";
  // The duty of the last 8 s (both motors, the pushes included, not the exit's stops): rms below
  // 0.25 of full scale. The paper's LQR's is above 0.8 on this plant
  // (Lockstep.LoadLqrBalancesWithoutTheLimitCycle measures both).
  ASSERT_GE(duties.size(), 2 * 12000u);
  double sum = 0.0;
  const std::size_t to = duties.size() - 2;
  const std::size_t from = to - 2 * 8000;
  for (std::size_t i = from; i < to; ++i) sum += std::pow(duties[i].raw / 1e5, 2);
  const double rms = std::sqrt(sum / static_cast<double>(to - from));
  std::cerr << "duty rms over the last 8 s: " << rms << '\n';
  EXPECT_LT(rms, 0.25);
}

// Telemetry through DDS while the robot balances: balancer-echo records the whole run (it was
// there before the first cycle), commands switch the controller live, a malformed one is
// rejected with an event, and an e-stop stops the motors on the bus. PID then LQR: this test is
// about the telemetry; the weighted controller is tested above.
TEST(EndToEnd, DdsTelemetryAndCommandsOnTheBalancingRobot) {
  namespace dds = balancer::dds;
  RobotRun robot("e2e-dds");
  const std::string dir = robot.dir();
  const std::string echo = BALANCER_ECHO_EXE;
  const std::string dds_cfg = dds::kLoopbackConfig;
  DutyRecorder bus;
  ASSERT_TRUE(bus.ok());
  ASSERT_TRUE(robot.start_simulator(0.0, 1)) << "balancer-sim did not create its socket";
  const pid_t events = spawn({"taskset", "-c", "0", echo, "events", "--csv", dir + "/events.csv",
                              "--quiet", "--cyclone-config", dds_cfg},
                             "/dev/null");
  const pid_t state = spawn({"taskset", "-c", "0", echo, "state", "--csv", dir + "/state.csv",
                             "--stats", "--quiet", "--cyclone-config", dds_cfg},
                            dir + "/echo-stats.json");
  robot.start_balancerd({"--controller", "pid", "--commands", "--wait-for-subscriber", "600"});
  // The test follows the simulated time through the diagnostics (10 Hz, stamped on the loop's
  // clock): commands go out at given world times, however slowly the machine runs, and the run
  // ends once the e-stop has been in force for 2 s of world time.
  dds::use_config_file(dds_cfg);
  dds::Participant p(0);
  dds::Reader<balancer_msg_dds__Diagnostics_> diagnostics(
      p, &balancer_msg_dds__Diagnostics__desc, dds::kDiagnosticsTopic, dds::kDiagnosticsQos);
  double world_s = 0.0;
  double estop_seen_s = -1.0;
  const auto wait_world = [&](double t_s, bool after_estop = false) {
    balancer_msg_dds__Diagnostics_ d[8];
    const auto end = std::chrono::steady_clock::now() + 1200s;
    while (std::chrono::steady_clock::now() < end) {
      const std::size_t n = diagnostics.take(std::span(d));
      for (std::size_t i = 0; i < n; ++i) {
        world_s = std::max(world_s, d[i].stamp_ns * 1e-9);
        if (d[i].loop_state == 6 && estop_seen_s < 0.0) estop_seen_s = d[i].stamp_ns * 1e-9;
      }
      if (after_estop ? estop_seen_s >= 0.0 && world_s >= estop_seen_s + t_s : world_s >= t_s)
        return true;
      std::this_thread::sleep_for(5ms);
    }
    return false;
  };
  const auto send = [&](const std::string& what) {
    return wait_exit(spawn({"taskset", "-c", "0", echo, "--send", what, "--timeout", "600",
                            "--cyclone-config", dds_cfg},
                           ""));
  };
  // The switch as an operator sends it (balancer-echo --send, also tested on the host:
  // EchoCli.SendsEachCommandAndWaitsForItsAcknowledgement); a malformed command and the e-stop
  // from the test's own writer, which has long been matched and has no start-up to go through.
  ASSERT_TRUE(wait_world(3.0));
  EXPECT_EQ(send("controller=lqr"), 0);
  dds::Writer<balancer_msg_dds__Command_> commands(p, &balancer_msg_dds__Command__desc,
                                                   dds::kCommandTopic, dds::kCommandQos);
  ASSERT_TRUE(commands.wait_for_match(600s));
  const auto command = [&](std::uint64_t seq, std::uint8_t kind) {
    balancer_msg_dds__Command_ c{};
    c.sequence_number = seq;
    c.command = kind;
    ASSERT_TRUE(commands.write(c));
    EXPECT_TRUE(commands.wait_for_acks(600s));
  };
  command(777001, 9);            // a command number no CLI would send
  ASSERT_TRUE(wait_world(0.0));  // the newest diagnostics: the world time now
  const double switched_s = world_s;
  ASSERT_TRUE(wait_world(switched_s + 1.5)) << "LQR drives for a while";
  command(777002, 2);  // e-stop
  ASSERT_TRUE(wait_world(2.0, true)) << "the e-stop never showed in the diagnostics";
  kill(robot.balancerd(), SIGTERM);
  EXPECT_EQ(robot.wait_balancerd(), 0) << "balancerd exits 0 on SIGTERM";
  std::this_thread::sleep_for(500ms);
  kill(state, SIGTERM);
  EXPECT_EQ(wait_exit(state), 0);
  kill(events, SIGTERM);
  EXPECT_EQ(wait_exit(events), 0);
  robot.stop_simulator();
  std::this_thread::sleep_for(200ms);
  const auto duties = bus.stop();

  const auto r = read_json(dir + "/rt.json");
  EXPECT_EQ(r["state"], "estop") << r.dump(2);
  EXPECT_EQ(r["controller"], "lqr");
  EXPECT_FALSE(r["fell"].get<bool>());
  const auto cycles = r["cycles"].get<std::size_t>();
  EXPECT_EQ(r["telemetry"]["commands_rejected"], 1) << r.dump(2);
  EXPECT_EQ(r["telemetry"]["state_dropped"], 0) << "in lockstep the ring waits, it never drops";
  EXPECT_EQ(r["telemetry"]["write_failures"], 0);

  // Every state sample arrived, from the first cycle on.
  const auto stats = read_json(dir + "/echo-stats.json");
  EXPECT_EQ(stats["received"], cycles) << stats.dump();
  EXPECT_EQ(stats["lost"], 0) << stats.dump();
  EXPECT_EQ(stats["first_sequence"], 0) << stats.dump();

  // The recording is the robot's: each sample against the simulator's state in the same period
  // (stamps are simulated time: period n at n ms). The tilt rate (gyro-based, hardly filtered)
  // follows it closely; the tilt estimate is noisier than the truth under the gear's 30 Hz
  // chatter, so it gets the estimator's accuracy bound.
  auto st = read_csv(dir + "/state.csv");
  auto truth = read_csv(dir + "/truth.csv");
  ASSERT_EQ(st["stamp_ns"].size(), cycles);
  ASSERT_GT(truth["period"].size(), cycles) << "the world went on at least to the last period";
  std::vector<double> est_tilt, true_tilt, est_rate, true_rate;
  std::size_t lqr_from = 0, pid = 0;
  for (std::size_t i = 0; i < st["stamp_ns"].size(); ++i) {
    const auto n = static_cast<std::size_t>(std::llround(st["stamp_ns"][i] / 1e6));
    ASSERT_EQ(n, i) << "one sample per period, in order";
    ASSERT_EQ(truth["period"][n], static_cast<double>(n));
    if (st["controller"][i] == 1) ++pid;
    if (st["controller"][i] == 0 && lqr_from == 0) lqr_from = i;
    if (st["loop_state"][i] != 2) continue;  // balancing
    est_tilt.push_back(st["tilt_rad"][i]);
    true_tilt.push_back(truth["tilt_rad"][n]);
    est_rate.push_back(st["tilt_rate_rad_s"][i]);
    true_rate.push_back(truth["tilt_rate_rad_s"][n]);
  }
  ASSERT_GT(est_tilt.size(), 3000u) << "balancing from 1 s to the e-stop, at 4.5 s or later";
  const auto rms_diff = [](const std::vector<double>& a, const std::vector<double>& b) {
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(s / static_cast<double>(a.size()));
  };
  const auto correlation = [](const std::vector<double>& a, const std::vector<double>& b) {
    const double n = static_cast<double>(a.size());
    double ma = 0.0, mb = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) ma += a[i] / n, mb += b[i] / n;
    double ab = 0.0, aa = 0.0, bb = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      ab += (a[i] - ma) * (b[i] - mb);
      aa += (a[i] - ma) * (a[i] - ma);
      bb += (b[i] - mb) * (b[i] - mb);
    }
    return ab / std::sqrt(aa * bb);
  };
  const double rate_corr = correlation(est_rate, true_rate);
  const double tilt_err = rms_diff(est_tilt, true_tilt);
  std::cerr << "over " << est_tilt.size() << " samples: tilt rate correlation " << rate_corr
            << ", RMS difference " << rms_diff(est_rate, true_rate)
            << " rad/s; tilt RMS difference " << tilt_err << " rad\n";
  EXPECT_GT(rate_corr, 0.95);
  EXPECT_LT(tilt_err, 0.05);
  // The controller switch is in the recording: pid first, lqr from the switch to the end.
  EXPECT_GT(pid, 2000u);
  ASSERT_GT(lqr_from, 3000u) << "switched at 3 s of world time or later";
  for (std::size_t i = lqr_from; i < st["controller"].size(); ++i) {
    ASSERT_EQ(st["controller"][i], 0) << "row " << i;
  }

  // Events: the switch, the rejection (with the test's sequence number) and the e-stop.
  auto ev = read_csv(dir + "/events.csv");
  bool selected = false, rejected = false, estop = false, started = false;
  for (std::size_t i = 0; i < ev["kind"].size(); ++i) {
    const auto kind = static_cast<int>(ev["kind"][i]);
    started |= kind == 10;
    selected |= kind == 15 && ev["value"][i] == 0;
    rejected |= kind == 16 && ev["value"][i] == 777001;
    estop |= kind == 14;
  }
  EXPECT_TRUE(started);
  EXPECT_TRUE(selected);
  EXPECT_TRUE(rejected);
  EXPECT_TRUE(estop);

  // E-stop on the bus: from some cycle on, every duty command to both VESCs is zero, to the end.
  EXPECT_EQ(bus.dropped(), 0u) << "the test's own record of the bus is complete";
  expect_a_command_pair_per_cycle(duties, cycles);
  std::size_t last_nonzero = 0;
  for (std::size_t i = 0; i < duties.size(); ++i) {
    if (duties[i].raw != 0) last_nonzero = i + 1;
  }
  EXPECT_GT(last_nonzero, 2 * 4500u) << "the robot was driven until the e-stop (4.5 s or later)";
  EXPECT_GE(duties.size() - last_nonzero, 2 * 2000u) << "then zero duty for 2 s of world time";
  std::size_t estop_row = 0;
  while (estop_row < st["loop_state"].size() && st["loop_state"][estop_row] != 6) ++estop_row;
  EXPECT_EQ(last_nonzero, 2 * estop_row) << "the e-stop's own cycle already sent stops";
}

// Two lockstep runs with the same seed: the same world, byte for byte, and the same commands on
// the bus, frame for frame, whatever else the machine does meanwhile. (That another seed gives
// another run is shown in memory: Lockstep.TwoRunsWithTheSameSeedAreIdenticalAndAnotherSeedIsNot.)
TEST(EndToEnd, TwoLockstepRunsWithTheSameSeedAreIdentical) {
  std::vector<std::string> truths;
  std::vector<std::vector<DutyRecorder::Duty>> runs;
  for (const char* name : {"e2e-same-1", "e2e-same-2"}) {
    RobotRun robot(name);
    DutyRecorder bus;
    ASSERT_TRUE(bus.ok());
    ASSERT_TRUE(robot.start_simulator(3.0, 1));
    robot.start_balancerd({"--controller", "weighted", "--duration", "3"});
    ASSERT_EQ(robot.wait_balancerd(), 0);
    ASSERT_EQ(robot.wait_simulator(), 0);
    std::this_thread::sleep_for(200ms);
    runs.push_back(bus.stop());
    ASSERT_EQ(bus.dropped(), 0u);
    truths.push_back(read_file(robot.dir() + "/truth.csv"));
    EXPECT_EQ(read_json(robot.dir() + "/rt.json")["state"], "balancing");
  }
  ASSERT_EQ(truths[0].substr(0, 7), "period,");
  EXPECT_GT(truths[0].size(), 3000u * 60) << "3001 rows of state";
  EXPECT_TRUE(truths[0] == truths[1]) << "the truth logs differ";
  expect_a_command_pair_per_cycle(runs[0], 3000);
  ASSERT_EQ(runs[0].size(), runs[1].size());
  std::size_t nonzero = 0;
  for (std::size_t i = 0; i < runs[0].size(); ++i) {
    ASSERT_EQ(runs[0][i].vesc, runs[1][i].vesc) << "frame " << i;
    ASSERT_EQ(runs[0][i].raw, runs[1][i].raw) << "frame " << i;
    nonzero += runs[0][i].raw != 0 ? 1 : 0;
  }
  EXPECT_GT(nonzero, 3000u) << "the runs compared balanced the robot";
}

// A balancerd killed while balancing (SIGKILL: no handler runs) leaves its latch; the next start,
// as systemd's automatic restart would make it, comes up disarmed: the bus carries only stop
// commands from it, every cycle, until an operator arms it. Its clean end then clears the latch.
TEST(EndToEnd, AfterAKillTheNextStartIsDisarmedOnTheBus) {
  RobotRun robot("e2e-latch");
  DutyRecorder bus;
  ASSERT_TRUE(bus.ok());
  ASSERT_TRUE(robot.start_simulator(0.0, 1));
  robot.start_balancerd({"--controller", "lqr"});
  // Wait for the drive on the bus (not for a time): 1 s of warm-up in simulated time first.
  for (int i = 0; i < 60000 && bus.nonzero() < 100; ++i) std::this_thread::sleep_for(20ms);
  ASSERT_GE(bus.nonzero(), 100u) << "the first balancerd never drove";
  ASSERT_EQ(access(robot.latch_file().c_str(), F_OK), 0) << "the latch exists while it runs";
  kill(robot.balancerd(), SIGKILL);
  EXPECT_EQ(robot.wait_balancerd(), 128 + SIGKILL);
  ASSERT_EQ(access(robot.latch_file().c_str(), F_OK), 0) << "a killed run leaves its latch";

  robot.start_balancerd({"--controller", "lqr", "--duration", "3"});
  EXPECT_EQ(robot.wait_balancerd(), 0) << "the second balancerd ends after 3 s of its time";
  robot.stop_simulator();
  std::this_thread::sleep_for(200ms);
  const auto duties = bus.stop();
  const auto r = read_json(robot.dir() + "/rt.json");  // the second run's summary
  EXPECT_TRUE(r["started_disarmed_after_abnormal_exit"].get<bool>()) << r.dump(2);
  EXPECT_EQ(r["state"], "disarmed");
  EXPECT_EQ(r["balancing_cycles"], 0);
  const std::size_t cycles = r["cycles"].get<std::size_t>();
  EXPECT_GT(cycles, 2000u) << "late cycles after the relock are skipped, not made up";
  EXPECT_NE(access(robot.latch_file().c_str(), F_OK), 0) << "its clean end removed the latch";
  // From the bus: after the first run's last drive, only zero duties, at least a pair for every
  // cycle of the second run (and its exit stops).
  EXPECT_EQ(bus.dropped(), 0u);
  std::size_t last_drive = 0;
  for (std::size_t i = 0; i < duties.size(); ++i) {
    if (duties[i].raw != 0) last_drive = i;
  }
  ASSERT_GT(last_drive, 0u);
  EXPECT_GE(duties.size() - last_drive - 1, 2 * cycles + 2)
      << "the second run's commands all came after the first run's last drive, all zero";
}

}  // namespace
