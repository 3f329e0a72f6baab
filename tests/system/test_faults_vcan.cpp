// Every row of the fault table, injected into the running system on vcan0 and measured from the
// bus (label "vcan", through scripts/with-vcan): balancer-sim --fault makes a device misbehave,
// the very balancerd binary reacts, and a raw socket of the test records every frame. Closed
// loops run in lockstep, so a reaction is counted in simulated periods of 1 ms (the SYNC frames
// on the bus number them), never in the emulator's wall-clock time. scripts/faults runs these
// with BALANCER_FAULTS_MD set, and the rows they measure become docs/faults.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <optional>

#include "balancer/drivers/socketcan_bus.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "e2e_harness.hpp"
#include "operator.hpp"
#include "receive_for.hpp"

namespace balancer::e2e {
namespace {

constexpr std::int64_t kFaultPeriod = 2000;  ///< faults begin at 2 s: balancing for a second

using balancer::test::receive_for;

// The bus, period by period: period n is what follows SYNC(n-1) up to SYNC(n) (the simulator's
// device frames for n) and the commands after SYNC(n) (balancerd's answer to period n).
struct Timeline {
  explicit Timeline(const std::vector<BusRecorder::Frame>& frames) {
    std::int64_t sync = -1;
    for (const BusRecorder::Frame& x : frames) {
      const can_frame& f = x.f;
      if (const std::int64_t n = BusRecorder::sync_of(f); n >= 0) {
        sync = n;
        continue;
      }
      if (BusRecorder::is_duty(f)) {
        if (sync < 0) continue;
        auto& p = duties[sync];
        const bool left = (f.can_id & CAN_EFF_MASK) == 1;
        (left ? p.first : p.second) = BusRecorder::raw_duty(f);
        last_raw[left ? 0 : 1] = BusRecorder::raw_duty(f);
        last_command = std::max(last_command, sync);
        continue;
      }
      const std::int64_t device_period = sync + 1;
      const canid_t id = f.can_id & CAN_EFF_MASK;
      if ((f.can_id & CAN_EFF_FLAG) == 0) continue;
      if ((id & 0xFF) == 0x80 && ((id >> 8) & 0xFFFF) == 0xF02A) last_imu = device_period;
      for (int v = 0; v < 2; ++v) {
        const canid_t vesc = static_cast<canid_t>(v + 1);
        if (id == ((9u << 8) | vesc)) {
          last_status[v] = device_period;
          // STATUS bytes 6..7: the duty the VESC applies (x1000); 0 once it let go.
          const auto applied = static_cast<std::int16_t>((f.data[6] << 8) | f.data[7]);
          if (applied != 0) released[v] = -1;
          if (applied == 0 && released[v] < 0) released[v] = device_period;
        }
        if (id == ((27u << 8) | vesc)) last_status5[v] = device_period;
      }
    }
  }
  /// The first period from `from` on whose two commands are both stops, if every later one is
  /// too (-1 if there is none, or a drive after it).
  [[nodiscard]] std::int64_t stopped_for_good_from(std::int64_t from) const {
    std::int64_t first = -1;
    for (auto it = duties.lower_bound(from); it != duties.end(); ++it) {
      const bool stop = it->second.first == 0 && it->second.second == 0;
      if (stop && first < 0) first = it->first;
      if (!stop) first = -1;
    }
    return first;
  }
  [[nodiscard]] bool drove_in(std::int64_t from, std::int64_t to) const {
    for (auto it = duties.lower_bound(from); it != duties.end() && it->first < to; ++it) {
      if (it->second.first == 0 || it->second.second == 0) return false;
    }
    return true;
  }
  std::map<std::int64_t, std::pair<std::int32_t, std::int32_t>> duties;  ///< left, right raw
  std::int64_t last_imu = -1, last_command = -1;
  std::array<std::int32_t, 2> last_raw{};  ///< the last command to each VESC
  std::array<std::int64_t, 2> last_status{-1, -1}, last_status5{-1, -1}, released{-1, -1};
};

// What docs/faults.md says of a row, collected when BALANCER_FAULTS_MD names the file to write.
struct Measured {
  std::string fault, injected, reaction, required, state;
};
std::vector<Measured>& measured() {
  static std::vector<Measured> rows;
  return rows;
}

class FaultsDoc : public ::testing::Environment {
 public:
  void TearDown() override {
    const char* file = std::getenv("BALANCER_FAULTS_MD");
    if (file == nullptr || measured().empty()) return;
    std::ofstream out(file);
    out << "# Faults, injected and measured on the bus\n\n"
           "Written by `scripts/faults` (tests/system/test_faults_vcan.cpp): each fault injected "
           "into balancer-sim (`--fault`) or the process, the reaction read from the frames a "
           "raw socket of the test recorded on vcan0. In lockstep a reaction is counted in "
           "simulated periods of 1 ms (the SYNC frames on the bus number them), so it does not "
           "depend on how fast the machine runs. Each row is also a test, with the bound it "
           "asserts in the source. The faults that balancerd learns of from a poll or a "
           "status frame (the VESC's fault code, STATUS_4's temperature, STATUS_5's voltage) "
           "begin at 2.000 s, a period in which both are due: their figures are the best "
           "case, and the worst is one poll or status period (100 ms) later. The CAN interface "
           "rows run on vcan1 on the wall clock (lockstep cannot play a bus that goes away), "
           "their figures in the guest's milliseconds.\n\n"
           "| fault | injected | reaction on the bus | required | state at the end |\n"
           "| --- | --- | --- | --- | --- |\n";
    for (const Measured& m : measured()) {
      out << "| " << m.fault << " | `" << m.injected << "` | " << m.reaction << " | " << m.required
          << " | " << m.state << " |\n";
    }
  }
};
const auto* const kDoc = ::testing::AddGlobalTestEnvironment(new FaultsDoc);

std::string periods(std::int64_t n) {
  return std::to_string(n) + (n == 1 ? " period (" : " periods (") + std::to_string(n) + " ms)";
}

bool has_cause(const nlohmann::json& r, const std::string& cause) {
  const auto& c = r["fault_causes"];
  return std::find(c.begin(), c.end(), cause) != c.end();
}

// A lockstep run that ends by itself: balancer-sim for world_s seconds with sim_args, balancerd
// balancing with the LQR, both exiting 0; every frame of it on the bus (a complete record).
std::vector<BusRecorder::Frame> run_to_the_end(RobotRun& robot, double world_s,
                                               const std::vector<std::string>& sim_args) {
  BusRecorder bus;
  EXPECT_TRUE(bus.ok());
  EXPECT_TRUE(robot.start_simulator(world_s, 1, sim_args));
  robot.start_balancerd({"--controller", "lqr"});
  EXPECT_EQ(robot.wait_balancerd(), 0) << "balancerd ends cleanly when the simulator does";
  EXPECT_EQ(robot.wait_simulator(), 0);
  std::this_thread::sleep_for(200ms);
  (void)bus.stop();
  EXPECT_EQ(bus.dropped(), 0u) << "the test's record of the bus is complete";
  EXPECT_EQ(read_json(robot.dir() + "/sim.json")["missed_periods"], 0)
      << "every period in lockstep: no reaction was timed by the wall clock";
  return bus.frames();
}

// A device fault: balancerd balances, the fault begins at 2 s of world time, the run ends at
// 2.6 s (the simulator closes its encoder socket and balancerd ends cleanly).
struct DeviceRow {
  const char* fault;     ///< for the document
  const char* injected;  ///< balancer-sim --fault
  enum From { kFaultStart, kLastImu, kLastLeftStatus, kLastLeftStatus5 } from;
  int bound;  ///< periods from `from` to the first stops (for good)
  const char* cause;
  const char* required;
};

std::int64_t origin(const DeviceRow& row, const Timeline& t) {
  switch (row.from) {
    case DeviceRow::kFaultStart:
      return kFaultPeriod;
    case DeviceRow::kLastImu:
      return t.last_imu;
    case DeviceRow::kLastLeftStatus:
      return t.last_status[0];
    case DeviceRow::kLastLeftStatus5:
      return t.last_status5[0];
  }
  return kFaultPeriod;
}

const char* origin_text(DeviceRow::From f) {
  switch (f) {
    case DeviceRow::kFaultStart:
      return "after the fault began";
    case DeviceRow::kLastImu:
      return "after the last IMU frame";
    case DeviceRow::kLastLeftStatus:
      return "after its last STATUS";
    case DeviceRow::kLastLeftStatus5:
      return "after its last STATUS_5";
  }
  return "";
}

class DeviceFault : public ::testing::TestWithParam<DeviceRow> {};

TEST_P(DeviceFault, StopsOnTheBusWithinItsBoundAndNamesTheCause) {
  const DeviceRow& row = GetParam();
  std::string slug = std::string("fault-") + row.injected;
  std::replace_if(
      slug.begin(), slug.end(), [](char c) { return !std::isalnum(c); }, '-');
  RobotRun robot(slug);
  const Timeline t(run_to_the_end(robot, 2.6, {"--fault", row.injected}));
  const auto r = read_json(robot.dir() + "/rt.json");

  ASSERT_TRUE(t.drove_in(1100, kFaultPeriod)) << "balancing before the fault";
  const std::int64_t from = origin(row, t);
  ASSERT_GT(from, 1000);
  const std::int64_t stop = t.stopped_for_good_from(kFaultPeriod);
  ASSERT_GE(stop, kFaultPeriod) << "stop commands from some period on, to the end";
  const std::int64_t reaction = stop - from;
  std::cerr << row.injected << ": stops " << reaction << " periods " << origin_text(row.from)
            << " (period " << from << ")\n";
  EXPECT_GE(reaction, 0);
  EXPECT_LE(reaction, row.bound);
  EXPECT_EQ(r["state"], "fault") << r.dump(2);
  EXPECT_TRUE(has_cause(r, row.cause)) << r["fault_causes"].dump();
  measured().push_back({row.fault, std::string("--fault ") + row.injected,
                        periods(reaction) + " " + origin_text(row.from), row.required,
                        std::string("FAULT (") + row.cause + ")"});
}

INSTANTIATE_TEST_SUITE_P(
    EveryRow, DeviceFault,
    ::testing::Values(
        DeviceRow{"IMU silent", "imu-silent@2", DeviceRow::kLastImu, 5, "imu_stale",
                  "stops within 5 ms of the last IMU frame"},
        DeviceRow{"one motor driver silent (no status)", "motor-silent:left@2",
                  DeviceRow::kLastLeftStatus, 30, "left_motor_stale",
                  "both stopped within 3 status periods (30 ms)"},
        DeviceRow{"VESC fault (ABS_OVER_CURRENT)", "vesc-fault:right:4@2", DeviceRow::kFaultStart,
                  101, "right_driver_fault",
                  "stop; FAULT naming the driver (polled at 10 Hz: within 100 ms)"},
        DeviceRow{"VESC over-temperature (FETs at 95 C)", "over-temperature:left:95@2",
                  DeviceRow::kFaultStart, 101, "left_over_temperature",
                  "stop; FAULT naming the driver (STATUS_4 at 10 Hz)"},
        DeviceRow{"under-voltage (battery at 8.5 V)", "under-voltage:8.5@2", DeviceRow::kFaultStart,
                  101, "left_battery", "stop; FAULT naming the driver (STATUS_5 at 10 Hz)"},
        DeviceRow{"battery reading implausible (0 V)", "battery-reading:right:0@2",
                  DeviceRow::kFaultStart, 101, "right_battery", "stop; FAULT naming the driver"},
        DeviceRow{"battery reading missing (no STATUS_5)", "battery-missing:left@2",
                  DeviceRow::kLastLeftStatus5, 301, "left_battery",
                  "stop once 3 STATUS_5 periods old (300 ms)"},
        DeviceRow{"encoder parity errors", "encoder-parity:200@2", DeviceRow::kFaultStart, 3,
                  "encoder_stale", "FAULT after 3 failed reads in a row"},
        DeviceRow{"encoder error flag", "encoder-error:200@2", DeviceRow::kFaultStart, 3,
                  "encoder_stale", "FAULT after 3 failed reads in a row"},
        DeviceRow{"encoder all-zero replies (MISO low, chip gone)", "encoder-zero@2",
                  DeviceRow::kFaultStart, 3, "encoder_stale",
                  "FAULT after 3 failed reads in a row"},
        DeviceRow{"encoder all-one replies (MISO high)", "encoder-one@2", DeviceRow::kFaultStart, 3,
                  "encoder_stale", "FAULT after 3 failed reads in a row"}),
    [](const ::testing::TestParamInfo<DeviceRow>& i) {
      std::string name;
      for (const char* p = i.param.injected; *p != '@'; ++p) name += std::isalnum(*p) ? *p : '_';
      return name;
    });

// Malformed frames are counted (in the summary and in Diagnostics) and ignored: the robot
// balances on through 50 of them.
TEST(Faults, MalformedShortAndUnknownFramesAreCountedAndIgnored) {
  RobotRun robot("fault-corrupt-frames");
  const Timeline t(run_to_the_end(robot, 2.6, {"--fault", "corrupt-frames:50@2"}));
  EXPECT_TRUE(t.drove_in(1100, t.last_command)) << "it never stopped";
  const auto r = read_json(robot.dir() + "/rt.json");
  EXPECT_EQ(r["state"], "balancing");
  EXPECT_TRUE(r["fault_causes"].empty()) << r["fault_causes"].dump();
  // In turn: a short STATUS, a short STATUS_5, a STATUS_6, a short ARI, a short ACCS.
  EXPECT_EQ(r["imu"]["rejected"], 20) << r["imu"].dump();
  EXPECT_EQ(r["motors"]["left"]["rejected_frames"].get<int>() +
                r["motors"]["right"]["rejected_frames"].get<int>(),
            20)
      << r["motors"].dump();
  EXPECT_EQ(r["unknown_frames"], 10);
  measured().push_back({"malformed, short, unknown frames", "--fault corrupt-frames:50@2",
                        "none: balancing throughout; counted (20 IMU rejected, 20 driver "
                        "rejected, 10 unknown)",
                        "counted (in Diagnostics too), ignored", "balancing"});
}

// A signal to a balancing balancerd, sent once the bus shows the period it was meant for: the
// last frames balancerd puts on the bus are stops to both motors, after it had been driving.
struct SignalRow {
  int signal;
  const char* name;
  int exit_status;
};

class SignalFault : public ::testing::TestWithParam<SignalRow> {};

TEST_P(SignalFault, TheLastFramesOnTheBusAreStops) {
  const SignalRow& row = GetParam();
  RobotRun robot(std::string("fault-") + row.name);
  BusRecorder bus;
  ASSERT_TRUE(bus.ok());
  ASSERT_TRUE(robot.start_simulator(0.0, 1));
  robot.start_balancerd({"--controller", "lqr"});
  for (int i = 0; i < 60000 && bus.sync_period() < kFaultPeriod; ++i)
    std::this_thread::sleep_for(20ms);
  ASSERT_GE(bus.sync_period(), kFaultPeriod) << "the run never reached 2 s";
  const std::int64_t sent_at = bus.sync_period();
  kill(robot.balancerd(), row.signal);
  EXPECT_EQ(robot.wait_balancerd(), row.exit_status);
  robot.stop_simulator();
  std::this_thread::sleep_for(200ms);
  const auto duties = bus.stop();
  ASSERT_EQ(bus.dropped(), 0u);
  const Timeline t(bus.frames());
  ASSERT_TRUE(t.drove_in(1100, sent_at)) << "balancing when the signal came";
  ASSERT_GE(duties.size(), 2u);
  EXPECT_EQ(duties[duties.size() - 2].vesc, 1);
  EXPECT_EQ(duties[duties.size() - 2].raw, 0) << "the last command to VESC 1";
  EXPECT_EQ(duties[duties.size() - 1].vesc, 2);
  EXPECT_EQ(duties[duties.size() - 1].raw, 0) << "the last command to VESC 2";
  std::size_t drives_after = 0;  // every command after the signal's period was a stop
  for (auto it = t.duties.upper_bound(sent_at); it != t.duties.end(); ++it) {
    drives_after += it->second.first != 0 || it->second.second != 0 ? 1 : 0;
  }
  measured().push_back({row.name, std::string("kill -") + row.name + " balancerd",
                        "the last frames on the bus: stops to both motors (" +
                            std::to_string(drives_after) +
                            " drive cycles after the period the "
                            "signal was sent in)",
                        row.exit_status == 0 ? "stop commands before exit, exit 0"
                                             : "stop commands on the bus before the process dies",
                        "exit " + std::to_string(row.exit_status)});
}

INSTANTIATE_TEST_SUITE_P(EveryRow, SignalFault,
                         ::testing::Values(SignalRow{SIGTERM, "TERM", 0},
                                           SignalRow{SIGINT, "INT", 0}, SignalRow{SIGHUP, "HUP", 0},
                                           SignalRow{SIGSEGV, "SEGV", 128 + SIGSEGV},
                                           SignalRow{SIGABRT, "ABRT", 128 + SIGABRT}),
                         [](const ::testing::TestParamInfo<SignalRow>& i) {
                           return std::string(i.param.name);
                         });

// SIGKILL runs no handler: the last command stays until the VESC's own timeout (the firmware's
// APPCONF_TIMEOUT_MSEC, 1 s, as balancer-sim plays it), which the VESCs' STATUS frames on the
// bus show as the duty they apply falling to zero. The simulator goes on in real time once
// balancerd stops answering.
TEST(Faults, AfterSigkillTheVescsOwnTimeoutReleasesTheMotors) {
  RobotRun robot("fault-KILL");
  BusRecorder bus;
  ASSERT_TRUE(bus.ok());
  ASSERT_TRUE(robot.start_simulator(4.0, 1, {"--lockstep-timeout", "1"}));
  robot.start_balancerd({"--controller", "lqr"});
  for (int i = 0; i < 60000 && bus.sync_period() < kFaultPeriod; ++i)
    std::this_thread::sleep_for(20ms);
  ASSERT_GE(bus.sync_period(), kFaultPeriod);
  kill(robot.balancerd(), SIGKILL);
  EXPECT_EQ(robot.wait_balancerd(), 128 + SIGKILL);
  EXPECT_EQ(robot.wait_simulator(), 0);
  std::this_thread::sleep_for(200ms);
  (void)bus.stop();
  ASSERT_EQ(bus.dropped(), 0u);
  const Timeline t(bus.frames());
  // The kill may land between a cycle's two commands: each VESC's own last one counts.
  EXPECT_TRUE(t.last_raw[0] != 0 && t.last_raw[1] != 0) << "killed while driving";
  // On the bus, both VESCs' STATUS end with zero applied duty. When they began to is the
  // model's record (truth.csv, the bridge voltage): a tiny last duty already shows as 0 in
  // STATUS (x1000) while it still drives.
  EXPECT_GE(t.released[0], 0) << "VESC 1's last STATUS: released";
  EXPECT_GE(t.released[1], 0) << "VESC 2's last STATUS: released";
  const auto volts = read_csv(robot.dir() + "/truth.csv").at("voltage_V");
  std::int64_t released = -1;  // the first period from which the bridges stay at 0 V
  for (std::size_t n = 0; n < volts.size(); ++n) {
    if (volts[n] != 0.0) released = -1;
    if (volts[n] == 0.0 && released < 0) released = static_cast<std::int64_t>(n);
  }
  ASSERT_GT(released, t.last_command) << "released after the last command";
  const std::int64_t reaction = released - t.last_command;
  // The firmware timeout: 1000 periods without a command, then the next step.
  EXPECT_GE(reaction, 1000);
  EXPECT_LE(reaction, 1002);
  measured().push_back({"SIGKILL of balancerd", "kill -KILL balancerd",
                        "the bridges at 0 V " + periods(reaction) +
                            " after the last command (firmware timeout 1 s); both VESCs' "
                            "STATUS on the bus end at zero duty",
                        "the VESCs' own timeout stops the motors", "motors released"});
}

// A push beyond what the controller can catch: stops from the cycle the estimate crosses
// rt.fall_tilt_rad (0.8 rad), compared here with the period the model's own tilt crosses it.
TEST(Faults, AFallStopsTheMotorsAndEndsFallen) {
  RobotRun robot("fault-fall");
  const Timeline t(run_to_the_end(robot, 3.0, {"--push", "1.0:20"}));
  const auto truth = read_csv(robot.dir() + "/truth.csv");
  const auto& tilt = truth.at("tilt_rad");
  std::int64_t crossed = -1;
  for (std::size_t n = 0; n < tilt.size() && crossed < 0; ++n) {
    if (std::abs(tilt[n]) > 0.8) crossed = static_cast<std::int64_t>(n);
  }
  ASSERT_GT(crossed, 2000) << "the push at 2 s toppled it";
  const std::int64_t stop = t.stopped_for_good_from(2000);
  ASSERT_GE(stop, 2000);
  const std::int64_t reaction = stop - crossed;
  std::cerr << "fall: the model crossed 0.8 rad at period " << crossed << ", stops from " << stop
            << "\n";
  // The estimate may cross before the truth does (measured: 15 periods before, at a tilt rate
  // of several rad/s); it must never be later than one cycle after it.
  EXPECT_LE(reaction, 1) << "stops no later than the cycle after the true crossing";
  const auto r = read_json(robot.dir() + "/rt.json");
  EXPECT_EQ(r["state"], "fallen");
  measured().push_back({"tilt beyond the fall limit", "balancer-sim --push 1.0:20",
                        "stops " + std::to_string(reaction) +
                            " periods from the period the model's tilt crossed 0.8 rad "
                            "(negative: the estimate crossed first; balancerd stops in the "
                            "cycle its estimate crosses)",
                        "motors off within one cycle; FALLEN", "FALLEN"});
}

// Without the right to SCHED_FIFO (RLIMIT_RTPRIO 0 and no CAP_SYS_NICE, as an unprivileged
// service would be): a message that says what to grant, exit 1, and no command on the bus.
// With rt.scheduling: other (a development machine) the same start runs.
TEST(Faults, WithoutRealTimePermissionItRefusesToStartUnlessTheConfigAllowsIt) {
  RobotRun robot("fault-no-rt");
  BusRecorder bus;
  ASSERT_TRUE(bus.ok());
  ASSERT_TRUE(robot.start_simulator(1.5, 1));
  const std::string log = robot.dir() + "/balancerd.log";
  const auto unprivileged = [&](const std::string& extra) {
    const std::string cmd =
        "prlimit --rtprio=0 setpriv --inh-caps=-sys_nice "
        "--bounding-set=-sys_nice " BALANCERD_EXE " --config " +
        kConfig + " --config " + kLockstepConfig + " --config " + robot.dir() + "/latch.yaml" +
        extra + " --sim-time --can vcan0 --spi-socket " + robot.dir() +
        "/encoder.sock --controller lqr 2> " + log + " > /dev/null";
    return wait_exit(spawn({"sh", "-c", cmd}, ""));
  };
  std::ofstream(robot.dir() + "/latch.yaml") << "rt:\n  latch_file: " << robot.latch_file() << "\n";
  EXPECT_EQ(unprivileged(""), 1);
  const std::string refused = read_file(log);
  // The first real-time thread to start (the DDS publisher's, or the loop's) is refused.
  EXPECT_NE(refused.find("SCHED_FIFO"), std::string::npos) << refused;
  EXPECT_NE(refused.find("needs CAP_SYS_NICE or LimitRTPRIO"), std::string::npos)
      << "what to grant";
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(bus.nonzero(), 0u);
  std::ofstream(robot.dir() + "/other.yaml")
      << "rt:\n  scheduling: other\ntelemetry:\n  publisher_priority: 0\n";
  EXPECT_EQ(unprivileged(" --config " + robot.dir() + "/other.yaml"), 0)
      << read_file(log) << "\nruns to the simulator's end without real-time scheduling";
  robot.stop_simulator();  // ended by itself if balancerd ran; told to otherwise
  (void)bus.stop();
  EXPECT_GT(bus.nonzero(), 0u) << "and balanced";
  measured().push_back({"no RT permission at start-up",
                        "prlimit --rtprio=0 setpriv --bounding-set=-sys_nice balancerd",
                        "exit 1 before any command, naming SCHED_FIFO and what to grant; with "
                        "rt.scheduling: other and telemetry.publisher_priority: 0 it runs",
                        "clear message, exit non-zero, unless the config allows running "
                        "without RT",
                        "not started"});
}

// The interface down, then up; then removed and created again (a new ifindex: the old socket
// stays unbound for good). Each time the bus notices from its own send or receive, reports the
// link down, tries to reopen once per 100 ms (never a busy loop), and once the interface is
// back (its own thread reopens, not the loop's calls) its frames reach another socket again
// (cansend's, and a raw socket of the test). On
// vcan1, so that no other test's vcan0 goes away. On the wall clock: no closed loop here, and
// the bounds are counts of attempts per elapsed time, not durations. What the loop makes of a
// link that is down (a FAULT naming it, an arm after it is back) is tested on the in-memory bus
// (ControlLoop.ACanLinkDownIsAFaultAndAfterItComesBackAnArmIsNeeded) and, with balancerd
// running, in the next test.
TEST(Faults, CanInterfaceDownUpAndRecreatedTheSocketIsReopened) {
  CanBusConfig c;
  c.interface = "vcan1";
  c.filters = {{CAN_EFF_FLAG | 0x0905, CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_EFF_MASK}};
  SocketCanBus bus(c);
  const int fd = bus.fd();
  std::array<RxFrame, 8> rx;
  std::string results;
  const can_frame probe = vesc::set_duty(7, 0.0);
  const auto works_again = [&](const char* phase, std::uint64_t reopens) {
    // Reopened within a few tries of 100 ms by the bus's own thread, with no call from the loop
    // (whose cycle must not open or close sockets); the loop's next receive takes the link as
    // up; then both directions work.
    const auto up = std::chrono::steady_clock::now();
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (bus.reopens_so_far() < reopens && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ASSERT_EQ(bus.reopens_so_far(), reopens) << phase << ": reopened while nobody called it";
    EXPECT_FALSE(bus.link_up()) << "the loop's view changes only in its own receive";
    (void)bus.receive(rx);
    ASSERT_TRUE(bus.link_up()) << phase;
    const long waited_ms = static_cast<long>(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - up).count());
    EXPECT_EQ(bus.fd(), fd) << "the same descriptor number, a new socket";
    ASSERT_EQ(std::system("cansend vcan1 00000905#FFFFFC18007BFF06"), 0);
    EXPECT_EQ(receive_for(bus, rx, std::chrono::milliseconds(2000)), 1u) << phase;
    // A plain CAN_RAW socket of the test, bound once the interface is back, sees what it sends.
    const int raw = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    ASSERT_GE(raw, 0);
    ifreq ifr{};
    std::strcpy(ifr.ifr_name, "vcan1");
    ASSERT_EQ(ioctl(raw, SIOCGIFINDEX, &ifr), 0);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    ASSERT_EQ(bind(raw, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    EXPECT_TRUE(bus.send(probe)) << phase;
    pollfd p{raw, POLLIN, 0};
    can_frame got{};
    const bool seen = poll(&p, 1, 5000) == 1 && read(raw, &got, sizeof got) == sizeof got;
    close(raw);
    EXPECT_TRUE(seen && got.can_id == probe.can_id) << phase << ": the frame sent after it";
    results += std::string(phase) + ": reopened after " + std::to_string(waited_ms) + " ms; ";
  };
  const auto down_for = [&](const char* how, const char* back) {
    ASSERT_EQ(std::system(how), 0);
    const std::uint64_t attempts_before = bus.counters().reopen_attempts;
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < 500; ++i) {  // half a second of a 1 kHz loop: each cycle sends and reads
      (void)bus.send(probe);
      (void)bus.receive(rx);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    EXPECT_FALSE(bus.link_up()) << how;
    const double elapsed_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::uint64_t attempts = bus.counters().reopen_attempts - attempts_before;
    std::cerr << how << ": " << attempts << " reopen attempts in " << elapsed_s << " s\n";
    results += std::string(how) + ": link down, " + std::to_string(attempts) +
               " reopen attempts in " + std::to_string(static_cast<int>(elapsed_s * 1000)) +
               " ms; ";
    EXPECT_LE(attempts, static_cast<std::uint64_t>(elapsed_s / 0.1) + 1) << "one per 100 ms";
    ASSERT_EQ(std::system(back), 0);
  };
  down_for("ip link set vcan1 down", "ip link set vcan1 up");
  works_again("after down and up", 1);
  EXPECT_EQ(bus.counters().link_downs, 1u);
  EXPECT_EQ(bus.counters().reopens, 1u);
  down_for("ip link del vcan1", "ip link add dev vcan1 type vcan && ip link set vcan1 up");
  works_again("after it was removed and created again", 2);
  EXPECT_EQ(bus.counters().link_downs, 2u);
  EXPECT_EQ(bus.counters().reopens, 2u);
  measured().push_back({"CAN interface down, then up; removed and re-created",
                        "ip link set vcan1 down / up; ip link del vcan1, add, up",
                        results + "frames both ways again (wall clock, the guest's)",
                        "FAULT, no crash, no busy loop; socket re-opened; re-arm on request",
                        "link up (the daemon's FAULT and arm: the next row)"});
}

// vcan1 back, whatever happened: a test that stops half-way leaves it to the next one.
struct Vcan1Restored {
  Vcan1Restored() = default;
  Vcan1Restored(const Vcan1Restored&) = delete;
  Vcan1Restored& operator=(const Vcan1Restored&) = delete;
  ~Vcan1Restored() {
    if (std::system("ip link add dev vcan1 type vcan 2>/dev/null; ip link set vcan1 up") != 0)
      std::fprintf(stderr, "could not restore vcan1: the next tests on it will fail\n");
  }
};

// Event kinds and FaultCause bits as Event.msg (dds_idl/src/dds_topics.cpp) and
// rt/.../loop_state_machine.hpp number them.
constexpr int kEventBalancing = 1, kEventResumed = 2, kEventArmed = 12, kEventFault = 18,
              kEventCanLink = 23;
constexpr long kCauseCanLinkDown = 1L << 14;

using Rows = std::vector<std::map<std::string, std::string>>;
long number(const std::map<std::string, std::string>& row, const std::string& field) {
  const auto it = row.find(field);
  return it == row.end() ? -1 : std::stol(it->second);
}
// The index just after the last event of this kind and value (0 if there is none).
std::size_t after_last(const Rows& events, long kind, long value) {
  std::size_t i = events.size();
  while (i > 0 &&
         !(number(events[i - 1], "kind") == kind && number(events[i - 1], "value") == value))
    --i;
  return i;
}

// The CAN interface goes down under a balancing balancerd and comes back, then is removed and
// created again: the row above, at the daemon's level, measured from the bus. On the wall clock
// (in lockstep a SYNC lost in the outage would stop the world for good), on vcan1, with the robot
// held on a stand (balancer-sim --held: no stall of the emulator topples it) and balancerd's IMU,
// STATUS and encoder limits at their widest (its drivers' health at 3 s); a stall may still fault
// it, so an arm is sent again until it drives, and once more just before the outage, so that it
// is armed when the link goes. The bus must show, each time: driving before the outage; once the
// interface is back, stops every cycle and nothing else until the operator's arm; then driving
// again. Nothing passes while the interface is away, so every frame stamped after the moment `ip
// link` is told to bring it up came after it was up. The interface stays away until balancerd's
// Diagnostics count the outage (a gate only, so that a stall cannot hide the whole outage from
// it). A removed interface takes the test's recorder with it: a new one is bound to the re-created
// interface before it is up. Beside the bus, balancerd's own events say why it stopped: a FAULT
// naming the link, one that needs an arm (a stale-device fault alone would stop it too).
TEST(Faults, TheCanInterfaceGoesDownOrAwayUnderBalancerdAndOnlyAnArmDrivesAgain) {
  const Vcan1Restored restore_vcan1;
  const Deadline deadline(std::chrono::seconds(540));  // below its TIMEOUT of 600 s
  RobotRun robot("fault-can-link", Clock::kWall, "vcan1");
  const std::string dir = robot.dir();
  const std::string overlay = dir + "/wall.yaml";
  // The drivers' health is taken as stale after 3 s instead of 0.3 s: balancerd expects STATUS_4,
  // STATUS_5 and fault-code answers at 1 Hz (the simulator sends them at 10 Hz).
  std::ofstream(overlay)
      << "devices:\n  motors:\n    status_timeout_s: 0.5\n"
         "    status4_rate_hz: 1\n    status5_rate_hz: 1\n    fault_poll_hz: 1\n"
         "  imu:\n    timeout_s: 0.1\n  encoder:\n    max_consecutive_failures: 100\n"
         "rt:\n  fault_resume_s: 0.5\ntelemetry:\n  commands:\n"
         "    enabled: true\n    start_armed: true\n";
  std::vector<std::unique_ptr<BusRecorder>> records;
  records.push_back(std::make_unique<BusRecorder>("vcan1"));
  ASSERT_TRUE(records.back()->ok());
  ASSERT_TRUE(robot.start_simulator(0.0, 1, {"--held"}));
  robot.start_balancerd({"--config", overlay, "--controller", "lqr"});
  ASSERT_GE(arm_until_it_drives(*records.back(), dir, false, deadline), 0)
      << "balancerd never drove on the wall clock";

  struct Outage {
    const char* name;
    const char* away;  ///< how it goes
    const char* add;   ///< how it is there again, still down ("" if it never left)
    const char* up;
    std::int64_t down_at = 0, up_at = 0, arm_at = 0;
    int arms = 0;
  };
  std::array<Outage, 2> outages{{
      {"down, then up", "ip link set vcan1 down", "", "ip link set vcan1 up"},
      {"removed, then created again", "ip link del vcan1", "ip link add dev vcan1 type vcan",
       "ip link set vcan1 up"},
  }};
  long downs = 0;
  for (Outage& o : outages) {
    // Armed when the link goes (a stall may have faulted it since it drove): an arm puts it in
    // waiting or warm-up, where no stale device faults it, or leaves it balancing.
    while (!arm(dir, deadline) && !deadline.passed()) {
    }
    o.down_at = realtime_ns();
    ASSERT_EQ(std::system(o.away), 0) << o.away;
    ++downs;
    long counted = -1;
    while (counted < downs && !deadline.passed()) {
      const Rows d = samples("diagnostics", 1, dir, deadline);
      if (!d.empty()) counted = number(d.back(), "can_link_downs");
    }
    ASSERT_EQ(counted, downs) << o.name << ": balancerd's Diagnostics never counted the outage";
    Rows before;  // its last 64
    while (before.empty() && !deadline.passed()) before = samples("events", 0, dir, deadline);
    const std::size_t i = after_last(before, kEventCanLink, 0);  // the link went
    ASSERT_GT(i, 0u) << o.name << ": no CAN_LINK event of the outage among the last 64";
    auto fault = std::find_if(before.begin() + static_cast<std::ptrdiff_t>(i), before.end(),
                              [](const auto& e) { return number(e, "kind") == kEventFault; });
    ASSERT_NE(fault, before.end()) << o.name << ": no FAULT after the link went down";
    EXPECT_NE(number(*fault, "value") & kCauseCanLinkDown, 0) << fault->at("text");
    EXPECT_EQ(fault->at("measure"), "0") << "a fault that needs an arm: " << fault->at("text");
    if (o.add[0] != '\0') {
      ASSERT_EQ(std::system(o.add), 0) << o.add;
      records.push_back(std::make_unique<BusRecorder>("vcan1"));
      ASSERT_TRUE(records.back()->ok());
    }
    const BusRecorder& bus = *records.back();
    const std::size_t stops_before = bus.stops();
    o.up_at = realtime_ns();
    ASSERT_EQ(std::system(o.up), 0) << o.up;
    // 2000 stops (a second of cycles) once it is back, however long that takes.
    while (bus.stops() < stops_before + 2000 && !deadline.passed())
      std::this_thread::sleep_for(10ms);
    ASSERT_GE(bus.stops(), stops_before + 2000) << o.name << ": no stops after it was back";
    o.arm_at = realtime_ns();
    o.arms = arm_until_it_drives(bus, dir, true, deadline);
    ASSERT_GE(o.arms, 1) << o.name << ": an arm after it was back never made it drive";
    Rows after;
    while (after.empty() && !deadline.passed()) after = samples("events", 0, dir, deadline);
    const std::size_t back = after_last(after, kEventCanLink, 1);  // it was back
    ASSERT_GT(back, 0u) << o.name << ": no CAN_LINK event of the return among the last 64";
    bool armed = false;
    for (std::size_t k = back; k < after.size() && !armed; ++k) {
      const long kind = number(after[k], "kind");
      armed = kind == kEventArmed && number(after[k], "value") == 1;
      EXPECT_NE(kind, kEventBalancing) << o.name << ": balancing before the arm";
      EXPECT_NE(kind, kEventResumed) << o.name << ": resumed before the arm";
    }
    EXPECT_TRUE(armed) << o.name << ": the arm is among the events after the return";
  }

  kill(robot.balancerd(), SIGTERM);
  EXPECT_EQ(robot.wait_balancerd(), 0);
  robot.stop_simulator();
  std::this_thread::sleep_for(200ms);
  std::vector<BusRecorder::Frame> frames;  // the whole run: each record's frames in turn
  for (const auto& r : records) {
    (void)r->stop();
    EXPECT_EQ(r->dropped(), 0u) << "the test's record of the bus is complete";
    frames.insert(frames.end(), r->frames().begin(), r->frames().end());
  }
  std::stable_sort(frames.begin(), frames.end(),
                   [](const auto& x, const auto& y) { return x.t_ns < y.t_ns; });
  const auto r = read_json(dir + "/rt.json");
  const auto ms = [](std::int64_t ns) { return std::to_string(ns / 1000000) + " ms"; };
  std::string figures;
  std::int64_t since = 0;  // the previous outage's arm
  for (const Outage& o : outages) {
    std::int64_t last_drive_before = 0, first_after_up = 0, first_drive_after_arm = 0;
    std::size_t stops_between = 0, drives_between = 0;
    for (const BusRecorder::Frame& x : frames) {
      if (!BusRecorder::is_duty(x.f)) continue;
      const bool drive = BusRecorder::raw_duty(x.f) != 0;
      if (x.t_ns > since && x.t_ns < o.down_at && drive) last_drive_before = x.t_ns;
      if (x.t_ns > o.up_at && first_after_up == 0) first_after_up = x.t_ns;
      if (x.t_ns > o.up_at && x.t_ns < o.arm_at) ++(drive ? drives_between : stops_between);
      if (x.t_ns > o.arm_at && drive && first_drive_after_arm == 0) first_drive_after_arm = x.t_ns;
    }
    since = o.arm_at;
    EXPECT_GT(last_drive_before, 0) << o.name << ": driving before the outage";
    EXPECT_EQ(drives_between, 0u) << o.name << ": once back, no drive before the arm";
    EXPECT_GE(stops_between, 2000u) << o.name << ": stops every cycle once back";
    EXPECT_GT(first_drive_after_arm, 0) << o.name << ": driving after the arm";
    figures += std::string(o.name) + ": the last drive " + ms(o.down_at - last_drive_before) +
               " before it; once back, balancerd's first frame " + ms(first_after_up - o.up_at) +
               " later, then " + std::to_string(stops_between) + " stops and no drive in the " +
               ms(o.arm_at - o.up_at) + " until the arm; driving " +
               ms(first_drive_after_arm - o.arm_at) + " after the arm was sent (" +
               std::to_string(o.arms) + " sent; DDS discovery and the 1 s warm-up included); ";
  }
  std::size_t last_duties = 0;  // the exit stops: the run's last duty to each VESC is zero
  for (auto it = frames.rbegin(); it != frames.rend() && last_duties < 2; ++it) {
    if (!BusRecorder::is_duty(it->f)) continue;
    EXPECT_EQ(BusRecorder::raw_duty(it->f), 0) << "an exit stop";
    ++last_duties;
  }
  EXPECT_EQ(last_duties, 2u);
  EXPECT_EQ(r["can"]["link_downs"], 2) << r["can"].dump();
  EXPECT_EQ(r["can"]["reopens"], 2) << r["can"].dump();
  figures +=
      "each outage's FAULT named the link and needed an arm (balancerd's events); "
      "link_downs " +
      r["can"]["link_downs"].dump() + ", reopens " + r["can"]["reopens"].dump() +
      " (wall clock, the guest's)";
  std::cerr << figures << "\n";
  measured().push_back(
      {"CAN interface down, then up; removed and re-created, under a balancing balancerd",
       "balancer-sim --held on vcan1; ip link set vcan1 down / up; ip link del vcan1 / add, up "
       "(each until balancerd's Diagnostics count it); balancer-echo --send arm",
       figures, "FAULT; socket re-opened; stops until re-armed on request",
       "balancing after each arm; exit 0 on SIGTERM"});
}

}  // namespace
}  // namespace balancer::e2e
