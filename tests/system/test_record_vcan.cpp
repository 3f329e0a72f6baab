// balancerd --record on vcan0, then balancer-lab replay: the very binary's recording, in lockstep
// and on the wall clock, replayed bit for bit; the replay's duties checked against the duty
// frames the test's own socket took off the bus; the recording played onto a bus by canplayer.
#include <gtest/gtest.h>
#include <linux/can.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "e2e_harness.hpp"
#include "support/mcap_check.hpp"

using namespace balancer::e2e;

namespace {

// A can-utils log line's frame ("(s.us) iface ID#DATA"), parsed by the test itself.
struct LogFrame {
  std::uint32_t id = 0;  ///< as the log writes it (extended ids without CAN_EFF_FLAG)
  bool extended = false;
  std::string data;  ///< hex
};
LogFrame parse_log_line(const std::string& line) {
  std::istringstream in(line);
  std::string stamp, iface, frame;
  in >> stamp >> iface >> frame;
  const std::size_t hash = frame.find('#');
  LogFrame f;
  f.id = static_cast<std::uint32_t>(std::stoul(frame.substr(0, hash), nullptr, 16));
  f.extended = hash == 8;
  f.data = frame.substr(hash + 1);
  return f;
}
std::vector<std::string> lines_of(const std::string& file) {
  std::ifstream in(file);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}
// The duty commands of a log, as BusRecorder::stop() gives those on the bus.
std::vector<DutyRecorder::Duty> duties_of(const std::vector<std::string>& lines) {
  std::vector<DutyRecorder::Duty> out;
  for (const std::string& line : lines) {
    const LogFrame f = parse_log_line(line);
    if (f.extended && (f.id == 1 || f.id == 2) && f.data.size() == 8) {
      out.push_back(
          {static_cast<int>(f.id), static_cast<std::int32_t>(std::stoul(f.data, nullptr, 16))});
    }
  }
  return out;
}

struct Replayed {
  int exit_code = -1;
  nlohmann::json report;
};
Replayed replay(const std::string& dir, const std::string& file,
                const std::vector<std::string>& extra = {}) {
  std::vector<std::string> argv = {BALANCER_LAB_EXE, "replay", file, "--json"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  const std::string out = dir + "/replay.json";
  Replayed r;
  r.exit_code = wait_exit(spawn(argv, out));
  r.report = read_json(out);
  return r;
}

void expect_bit_for_bit(const std::string& dir, const std::string& file,
                        const std::vector<DutyRecorder::Duty>& on_the_bus) {
  const Replayed r = replay(dir, file, {"--emit", dir + "/replayed.log"});
  EXPECT_EQ(r.exit_code, 0) << r.report.dump(2);
  EXPECT_TRUE(r.report["bit_exact"].get<bool>()) << r.report.dump(2);
  const nlohmann::json& rec = r.report["recorded"];
  EXPECT_EQ(rec["mismatched_entry_points"], 0) << rec["first_mismatch"];
  EXPECT_EQ(rec["frames_sent"], rec["recorded_frames_sent"]);
  EXPECT_GT(rec["cycles"].get<std::uint64_t>(), 0u);
  // What the replay computed is what went onto the bus, seen by the test's own socket.
  const std::vector<DutyRecorder::Duty> replayed = duties_of(lines_of(dir + "/replayed.log"));
  ASSERT_EQ(replayed.size(), on_the_bus.size());
  for (std::size_t i = 0; i < replayed.size(); ++i) {
    ASSERT_EQ(replayed[i].vesc, on_the_bus[i].vesc) << "duty " << i;
    ASSERT_EQ(replayed[i].raw, on_the_bus[i].raw) << "duty " << i;
  }
  // Another controller from the same measurements: other duties, no claim of bit for bit.
  const Replayed pid = replay(dir, file, {"--controller", "pid"});
  EXPECT_EQ(pid.exit_code, 0) << "the recorded controller's replay decides the exit code";
  EXPECT_EQ(pid.report["replayed"]["controller"], "pid") << pid.report.dump(2);
  EXPECT_EQ(pid.report["replayed"]["cycles"], rec["cycles"]);
}

TEST(Record, ALockstepRunReplaysBitForBitAndPlaysIntoCanplayer) {
  RobotRun robot("record-lockstep");
  DutyRecorder bus;
  ASSERT_TRUE(bus.ok());
  const std::string file = robot.dir() + "/frames.log";
  ASSERT_TRUE(robot.start_simulator(3.0, 1)) << "balancer-sim did not create its socket";
  robot.start_balancerd({"--controller", "load-lqr", "--duration", "3", "--record", file});
  ASSERT_EQ(robot.wait_balancerd(), 0);
  EXPECT_EQ(robot.wait_simulator(), 0);
  std::this_thread::sleep_for(200ms);
  const auto duties = bus.stop();
  ASSERT_EQ(bus.dropped(), 0u) << "the test's own record of the bus is complete";
  const auto rt = read_json(robot.dir() + "/rt.json");
  EXPECT_EQ(rt["record"]["entries_lost"], 0) << "simulated time waits for the writer";
  EXPECT_FALSE(rt["record"]["write_failed"].get<bool>());
  EXPECT_EQ(rt["cycles"], 3000);
  expect_a_command_pair_per_cycle(duties, 3000);
  const std::vector<std::string> lines = lines_of(file);
  EXPECT_EQ(rt["record"]["frames"], lines.size());
  expect_bit_for_bit(robot.dir(), file, duties);

  // canplayer parses every line and puts its frame on vcan1 (nothing else there), paced by the
  // stamps; a raw socket of the test with a queue for all of them takes them off in order.
  const std::vector<std::string> part(lines.begin(),
                                      lines.begin() + std::min<std::size_t>(lines.size(), 5000));
  {
    std::ofstream out(robot.dir() + "/part.log");
    for (const std::string& l : part) out << l << '\n';
  }
  BusRecorder played("vcan1");
  ASSERT_TRUE(played.ok());
  EXPECT_EQ(
      wait_exit(spawn({"canplayer", "-I", robot.dir() + "/part.log", "vcan1=vcan0"}, "/dev/null")),
      0);
  std::this_thread::sleep_for(200ms);
  (void)played.stop();
  ASSERT_EQ(played.dropped(), 0u);
  ASSERT_EQ(played.frames().size(), part.size());
  for (std::size_t i = 0; i < part.size(); ++i) {
    const LogFrame want = parse_log_line(part[i]);
    const can_frame& got = played.frames()[i].f;
    ASSERT_EQ(got.can_id & CAN_EFF_MASK, want.id) << part[i];
    ASSERT_EQ((got.can_id & CAN_EFF_FLAG) != 0, want.extended) << part[i];
    std::string hex;
    for (int b = 0; b < got.len; ++b) {
      char two[3];
      std::snprintf(two, sizeof two, "%02X", got.data[b]);
      hex += two;
    }
    ASSERT_EQ(hex, want.data) << part[i];
  }
}

// On the wall clock under emulation the loop may overrun, fault and stop: whatever it did, the
// replay does the same. 3 s of a run fits the recorder's ring (about 4 s) even if its writer
// never ran meanwhile, so nothing is lost whatever the emulator's speed.
TEST(Record, AWallClockRunReplaysBitForBit) {
  RobotRun robot("record-wall", Clock::kWall);
  DutyRecorder bus;
  ASSERT_TRUE(bus.ok());
  const std::string file = robot.dir() + "/frames.log";
  // The drivers' health timeouts of the wall-clock fault test (the emulator's stalls are long),
  // so that the loop has a chance to balance; the test holds whatever it did.
  const std::string overlay = robot.dir() + "/wall.yaml";
  std::ofstream(overlay)
      << "devices:\n  motors:\n    status_timeout_s: 0.5\n"
         "    status4_rate_hz: 1\n    status5_rate_hz: 1\n    fault_poll_hz: 1\n"
         "  imu:\n    timeout_s: 0.1\n  encoder:\n    max_consecutive_failures: 100\n"
         "rt:\n  fault_resume_s: 0.5\n";
  ASSERT_TRUE(robot.start_simulator(0.0, 1));
  robot.start_balancerd(
      {"--config", overlay, "--controller", "lqr", "--duration", "3", "--record", file});
  EXPECT_EQ(robot.wait_balancerd(), 0);
  robot.stop_simulator();
  std::this_thread::sleep_for(200ms);
  const auto duties = bus.stop();
  ASSERT_EQ(bus.dropped(), 0u);
  const auto rt = read_json(robot.dir() + "/rt.json");
  std::cerr << "wall clock: " << rt["cycles"] << " cycles, " << rt["balancing_cycles"]
            << " balancing, " << rt["overruns"] << " overruns, state " << rt["state"] << '\n';
  EXPECT_EQ(rt["record"]["entries_lost"], 0);
  expect_bit_for_bit(robot.dir(), file, duties);
  const Replayed r = replay(robot.dir(), file);
  EXPECT_EQ(r.report["recorded"]["cycles"], rt["cycles"]);
  EXPECT_EQ(r.report["recorded"]["balancing_cycles"], rt["balancing_cycles"]);
  EXPECT_EQ(r.report["recorded"]["final_state"], rt["state"]);
  EXPECT_EQ(r.report["clock"], "wall");
}

// balancerd --record-mcap in lockstep: its own telemetry, every sample of it (the state writer is
// lossless in simulated time), as node's independent readers decode it.
TEST(Record, BalancerdsTelemetryAsMcapIsEverySampleItPublished) {
  RobotRun robot("record-mcap");
  const std::string file = robot.dir() + "/telemetry.mcap";
  ASSERT_TRUE(robot.start_simulator(2.0, 1)) << "balancer-sim did not create its socket";
  robot.start_balancerd({"--controller", "lqr", "--duration", "2", "--record-mcap", file});
  ASSERT_EQ(robot.wait_balancerd(), 0);
  EXPECT_EQ(robot.wait_simulator(), 0);
  const auto rt = read_json(robot.dir() + "/rt.json");
  const nlohmann::json j = balancer::test::check_mcap(file);
  ASSERT_TRUE(j.contains("topics"));
  const auto& state = j["topics"]["/balancer/state"];
  EXPECT_EQ(rt["cycles"], 2000);
  EXPECT_EQ(state["count"], rt["telemetry"]["state_written"]) << rt["telemetry"].dump();
  EXPECT_EQ(state["count"], 2000) << "state_decimation 1: one state a cycle";
  EXPECT_EQ(rt["mcap"]["topics"]["/balancer/state"]["lost"], 0) << rt["mcap"].dump();
  // One cycle after the other, 1 ms of simulated time apart, none twice or missed.
  std::uint64_t previous_seq = 0;
  std::int64_t previous_stamp = 0;
  for (const auto& m : state["messages"]) {
    const auto seq = std::stoull(m["sequence_number"].get<std::string>());
    const auto stamp = std::stoll(m["stamp_ns"].get<std::string>());
    if (&m != &state["messages"][0]) {
      ASSERT_EQ(seq, previous_seq + 1);
      ASSERT_EQ(stamp - previous_stamp, 1'000'000) << "sequence " << seq;
    }
    previous_seq = seq;
    previous_stamp = stamp;
  }
  EXPECT_EQ(state["messages"].back()["loop_state"], 2) << "balancing at the end (STATE_BALANCING)";
  EXPECT_EQ(j["topics"]["/balancer/diagnostics"]["count"], rt["telemetry"]["diagnostics_written"]);
  const auto& events = j["topics"]["/balancer/events"];
  EXPECT_EQ(events["count"], rt["telemetry"]["events_written"]);
  ASSERT_GT(events["count"].get<int>(), 1);
  EXPECT_EQ(events["messages"][0]["kind"], 10) << "STARTED first: " << events["messages"][0];
  EXPECT_EQ(events["messages"].back()["kind"], 11) << "STOPPING last";
}

// On the wall clock the state writer is best effort, and so is the recorder's reader: what it
// misses (gaps in the sequence numbers, the states the publisher dropped among them, and any
// before the first it took) is counted, and the file holds the rest, up to the last one.
TEST(Record, AWallClockRunsTelemetryAsMcapIsWhatItPublishedLessWhatItCounted) {
  RobotRun robot("record-mcap-wall", Clock::kWall);
  const std::string file = robot.dir() + "/telemetry.mcap";
  ASSERT_TRUE(robot.start_simulator(0.0, 1));
  robot.start_balancerd({"--controller", "lqr", "--duration", "2", "--record-mcap", file});
  EXPECT_EQ(robot.wait_balancerd(), 0);
  robot.stop_simulator();
  const auto rt = read_json(robot.dir() + "/rt.json");
  const nlohmann::json j = balancer::test::check_mcap(file);
  ASSERT_TRUE(j.contains("topics"));
  const std::uint64_t recorded = j["topics"]["/balancer/state"]["count"];
  const std::uint64_t lost = rt["mcap"]["topics"]["/balancer/state"]["lost"];
  std::cerr << "wall clock: " << rt["telemetry"]["state_written"] << " states published, "
            << recorded << " in the MCAP file, " << lost << " missed\n";
  EXPECT_GT(recorded, 0u);
  const auto& published = rt["telemetry"];
  ASSERT_EQ(published["write_failures"], 0) << published.dump();
  EXPECT_EQ(recorded + lost, published["state_written"].get<std::uint64_t>() +
                                 published["state_dropped"].get<std::uint64_t>())
      << "every state the loop numbered, recorded or counted";
  const auto& states = j["topics"]["/balancer/state"]["messages"];
  EXPECT_EQ(std::stoull(states.back()["sequence_number"].get<std::string>()) + 1, recorded + lost);
  EXPECT_EQ(rt["mcap"]["topics"]["/balancer/state"]["written"], recorded);
  EXPECT_EQ(rt["mcap"]["topics"]["/balancer/state"]["unwritten"], 0);
  EXPECT_EQ(rt["mcap"]["error"], "");
}

// A recording that cannot be written is a mistake a person must fix: balancerd refuses to start
// (EX_CONFIG, which its unit does not restart on) before its loop sends anything.
TEST(Record, AnUnwritableRecordingStopsBalancerdAtStartWithExit78) {
  RobotRun robot("record-unwritable");
  DutyRecorder bus;
  ASSERT_TRUE(bus.ok());
  ASSERT_TRUE(robot.start_simulator(0.0, 1));
  robot.start_balancerd({"--controller", "lqr", "--record", "/proc/balancer/frames.log"});
  EXPECT_EQ(robot.wait_balancerd(), 78);
  robot.start_balancerd({"--controller", "lqr", "--record-mcap", "/proc/balancer/run.mcap"});
  EXPECT_EQ(robot.wait_balancerd(), 78) << "--record-mcap";
  robot.stop_simulator();
  EXPECT_TRUE(bus.stop().empty()) << "no command went out";
}

}  // namespace
