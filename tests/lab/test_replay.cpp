// balancer-lab replay of what balancerd --record wrote, from a lockstep run in one process
// (support/lockstep_run.hpp).
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "balancer/config/config.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/lab/replay.hpp"
#include "balancer/rt/loop/telemetry.hpp"
#include "balancer/rt/recording/record_writer.hpp"
#include "balancer/rt/recording/recording.hpp"
#include "support/lockstep_run.hpp"

namespace balancer {
namespace {

using test::lockstep_run;
using test::LockstepRun;
using test::text;

// balancerd --record, then balancer-lab replay: the lockstep run above, recorded through the
// RecordingBus and RecordingSpi and written by the writer thread, replayed through a new loop
// from its files alone. Its frames must be those the run put on the wire, bit for bit: the duty
// frames the test took off the wire itself, the requests and the exit stops with them.
class Replay : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("balancer-replay-" + std::to_string(getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  // 6 s: LQR balances, the IMU is silent for 50 ms (a resume), encoder parity errors and corrupt
  // frames; load-lqr by command, its gap routine asked for, an e-stop, an arm, balancing again.
  LockstepRun record(const std::string& path) {
    const auto recorder = std::make_unique<Recorder>();
    RecordingHeader h;
    h.clock = "simulation";
    h.interface = "vcan0";
    h.controller = "lqr";
    h.commands = true;
    (void)load_config({BALANCER_CONFIG_DIR "/paper-robot.yaml"}, h.config_yaml);
    RecordWriter writer(*recorder, path, h);
    LockstepRun run =
        lockstep_run(1, 6.0, ControllerKind::kLqr,
                     {"imu-silent@2.3+0.05", "encoder-parity:2@2.4", "corrupt-frames:20@2.45"}, {},
                     {{2500, {CommandKind::kSelectController, ControllerKind::kLoadLqr}},
                      {3600, {CommandKind::kIdentifyGap}},
                      {4000, {CommandKind::kEstop}},
                      {4100, {CommandKind::kArm}}},
                     recorder.get());
    writer.finish();
    EXPECT_FALSE(writer.write_failed());
    EXPECT_EQ(recorder->dropped(), 0u) << "simulated time waits for the writer";
    return run;
  }
  static std::string companion_text(const std::string& path) {
    std::ifstream in(path + ".companion");
    return {std::istreambuf_iterator<char>(in), {}};
  }
  std::filesystem::path dir_;
};

std::vector<std::string> duty_texts(const std::vector<ReplayedFrame>& frames) {
  std::vector<std::string> out;
  for (const ReplayedFrame& f : frames) {
    if (vesc::decode_duty(f.frame)) out.push_back(text(f.frame));
  }
  return out;
}

TEST_F(Replay, ALockstepRecordingReplaysBitForBit) {
  const std::string path = (dir_ / "frames.log").string();
  const LockstepRun run = record(path);
  const Recording rec = read_recording(path);
  EXPECT_EQ(rec.lost, 0u);
  ReplayOptions keep;
  keep.keep_frames = true;
  const ReplayResult r = replay(rec, keep);
  EXPECT_EQ(r.mismatched_entry_points, 0u) << r.first_mismatch;
  EXPECT_EQ(r.spi_mismatches, 0u);
  EXPECT_EQ(r.cycles, 6001u) << "periods 0 to 6000";
  EXPECT_EQ(r.entry_points, 6003u) << "an overrun and the exit stop";
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.frames_sent, r.recorded_frames_sent);
  // The replayed duties are what went onto the wire (taken off it by the run, not recorded).
  EXPECT_EQ(duty_texts(r.frames), run.duty_frames);
  EXPECT_EQ(r.final_state, run.state);
  EXPECT_EQ(r.controller, ControllerKind::kLqr) << "it starts with the recorded controller";
  ASSERT_EQ(r.trace.trace.size(), 6001u) << "a state sample each cycle, for the figures";
  EXPECT_DOUBLE_EQ(r.trace.trace.back().t_s, 6.0);
  // The run did what the recording is to cover: a resume, the routine, the e-stop, balancing.
  EXPECT_EQ(run.state, LoopState::kBalancing);
  EXPECT_GT(r.balancing_cycles, 3000u);
  int estops = 0, resumes = 0, routines = 0;
  for (const auto& [period, e] : run.events) {
    estops += e.event == LoopEvent::kEmergencyStop;
    resumes += e.event == LoopEvent::kResumed;
    routines += e.event == LoopEvent::kGapRoutine &&
                e.a == static_cast<std::int64_t>(GapRoutineStep::kStarted);
  }
  EXPECT_EQ(estops, 1);
  EXPECT_EQ(resumes, 1);
  EXPECT_EQ(routines, 1);
  // FILE itself: one can-utils log line per frame received or sent, in the recorded order.
  std::vector<std::string> expected;
  for (const RecordEntry& e : rec.entries) {
    if (e.kind == RecordKind::kReceived || (e.kind == RecordKind::kSent && e.ok))
      expected.push_back(can_log_line(e.frame, e.t_ns, "vcan0"));
  }
  std::ifstream log(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(log, line);) lines.push_back(line);
  EXPECT_EQ(lines, expected);
  EXPECT_GT(lines.size(), 2 * r.frames_sent) << "the devices' frames and the loop's";
}

TEST_F(Replay, AnotherControllerOrOneChangedFrameIsSeen) {
  const std::string path = (dir_ / "frames.log").string();
  (void)record(path);
  const Recording rec = read_recording(path);
  ReplayOptions pid;
  pid.controller = ControllerKind::kPid;
  const ReplayResult other = replay(rec, pid);
  EXPECT_GT(other.mismatched_entry_points, 1000u) << "PID commands other duties";
  EXPECT_EQ(other.cycles, 6001u);
  EXPECT_EQ(other.controller, ControllerKind::kPid);
  // One IMU rate sample changed, while LQR balances (2 s): the estimate differs from there on,
  // and so do the duties.
  Recording changed = rec;
  bool balancing = false, found = false;
  for (RecordEntry& e : changed.entries) {
    balancing |= e.kind == RecordKind::kCycle && e.t_ns == 2'000'000'000;
    if (balancing && e.kind == RecordKind::kReceived &&
        (e.frame.can_id & 0x3FFFF00u) == 0x0F02A00u) {  // ARI, PGN 0xF02A
      e.frame.data[1] ^= 0x40;
      found = true;
      break;
    }
  }
  ASSERT_TRUE(found) << "the recording holds the IMU's ARI frames";
  const ReplayResult r = replay(changed, {});
  EXPECT_GT(r.mismatched_entry_points, 0u);
  EXPECT_NE(r.first_mismatch, "");
}

TEST_F(Replay, ARecordingWithALossIsReplayedUpToIt) {
  const std::string path = (dir_ / "frames.log").string();
  (void)record(path);
  std::string companion = companion_text(path);
  // A loss noted after the 2000th cycle, as the writer notes one.
  std::size_t at = 0;
  for (int cycles = 0; cycles <= 2000; ++cycles) at = companion.find("\ncycle ", at + 1);
  companion.insert(at + 1, "lost 7\n");
  ASSERT_EQ(companion.substr(companion.size() - 6), "end 0\n");
  companion.replace(companion.size() - 6, 6, "end 7\n");
  std::ofstream(path + ".companion", std::ios::trunc) << companion;
  const Recording rec = read_recording(path);
  EXPECT_EQ(rec.lost, 7u);
  const ReplayResult r = replay(rec, {});
  EXPECT_EQ(r.mismatched_entry_points, 0u) << r.first_mismatch;
  EXPECT_EQ(r.entry_points, 2000u) << "the 2000 cycles and the overrun before the loss, less the "
                                      "last, which the loss may have cut short";
  EXPECT_FALSE(r.complete);
}

// A recording cut off (a crash, a kill): no end line, and its last line without its newline.
TEST_F(Replay, ARecordingCutOffIsReplayedUpToItsLastWholeEntryPoint) {
  const std::string path = (dir_ / "frames.log").string();
  (void)record(path);
  std::string companion = companion_text(path);
  const std::size_t end = companion.rfind("end 0\n");
  ASSERT_EQ(end + 6, companion.size()) << "a finished recording ends so";
  companion.resize(end - 3);  // and the last entry cut short
  std::ofstream(path + ".companion", std::ios::trunc) << companion;
  const Recording rec = read_recording(path);
  EXPECT_FALSE(rec.ended);
  const ReplayResult r = replay(rec, {});
  EXPECT_EQ(r.mismatched_entry_points, 0u) << r.first_mismatch;
  EXPECT_EQ(r.entry_points, 6002u) << "all but the exit stop, whose last send is cut";
  EXPECT_FALSE(r.complete);
}

}  // namespace
}  // namespace balancer
