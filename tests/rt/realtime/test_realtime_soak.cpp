// 100,000 cycles of balancerd's loop after its real-time set-up (enter_realtime: memory locked,
// stack prefaulted), closing the loop with the simulated robot on the in-memory bus: the real
// drivers, estimation, every controller, the gap routine, commands, faults and the telemetry ring
// drained as the publisher drains it. In none of those cycles does this thread allocate on the
// heap (counted at malloc) or take a page fault (getrusage). Label "sim": the sanitizers' own
// allocators and shadow memory are not balancerd's, so this test does not run under them.
// A kernel that compacts memory may migrate even locked pages and fault one back
// (vm.compact_unevictable_allowed, off on PREEMPT_RT kernels); in the runs so far it has not.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <array>
#include <cmath>
#include <memory>

#include "balancer/config/simulation_file.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/loop/telemetry.hpp"
#include "balancer/rt/realtime/realtime_setup.hpp"
#include "balancer/rt/recording/recording.hpp"
#include "balancer/rt/rig/rig.hpp"
#include "balancer/sim/chip_spi.hpp"
#include "balancer/sim/fault_plan.hpp"
#include "balancer/sim/simulated_robot.hpp"
#include "support/alloc_counter.hpp"

namespace balancer {
namespace {

constexpr std::int64_t kMs = 1000000;
constexpr std::uint64_t kCycles = 100000;

struct Scheduled {
  std::uint64_t cycle;
  LoopCommand command;
  bool estop = false;
};

// Every controller in turn, the gap routine under load-lqr, an e-stop and the arms after it. The
// faults (a short IMU silence that resumes, a long one that does not, corrupt frames, bad encoder
// replies) and the pushes come from the simulated robot.
constexpr std::array<Scheduled, 9> kSchedule{{
    {8000, {CommandKind::kSelectController, ControllerKind::kLqr}},
    {16000, {CommandKind::kSelectController, ControllerKind::kPid}},
    {24000, {CommandKind::kSelectController, ControllerKind::kSwitching}},
    {32000, {CommandKind::kSelectController, ControllerKind::kLoadLqr}},
    {34000, {CommandKind::kIdentifyGap, ControllerKind::kLqr}},
    {50000, {CommandKind::kSelectController, ControllerKind::kWeighted}},
    {90000, {CommandKind::kArm, ControllerKind::kLqr}, true},  // the e-stop, then ...
    {95000, {CommandKind::kArm, ControllerKind::kLqr}},        // ... an arm
    {97000, {CommandKind::kDisarm, ControllerKind::kLqr}},
}};

// This thread's page faults so far, minor and major (-1: getrusage failed).
long page_faults() {
  rusage u{};
  if (getrusage(RUSAGE_THREAD, &u) != 0) return -1;
  return u.ru_minflt + u.ru_majflt;
}

TEST(RealtimeSoak, AHundredThousandCyclesMakeNoHeapAllocationAndNoPageFault) {
  const SimulationSetup c = load_simulation(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  std::vector<Fault> plan;
  for (const char* f :
       {"imu-silent@60+0.02", "corrupt-frames:50@65", "encoder-parity:1@66", "imu-silent@75+1"}) {
    plan.push_back(parse_fault(f));
  }
  std::vector<Push> pushes;
  for (double t = 3.0; t < 58.0; t += 5.0)
    pushes.push_back({t, (static_cast<int>(t) % 2 ? 1 : -1) * 0.4});
  SimulatedRobot world(simulated_robot_params(c), 0.05, pushes, 1, FaultPlan(plan, kMs));
  Rig rig(c);
  InMemoryCanBusConfig bc;
  bc.filters = rig.filters();
  InMemoryCanBus bus(bc);
  ChipSpi spi([&world] { return world.encoder_counts(); },
              [&world] { return world.encoder_line(); });
  // Recorded, as balancerd --record records its loop: the test takes the writer's place.
  const auto recorder = std::make_unique<Recorder>();
  RecordingBus recording_bus(bus, *recorder);
  RecordingSpi recording_spi(spi, *recorder);
  As5047pEncoder encoder(recording_spi);
  Config config = c;
  config.telemetry.commands_enabled = true;
  LogRing log;
  const auto telemetry = std::make_unique<Telemetry>();
  const auto timing = std::make_unique<CyclicStats>();
  ControlLoop loop(config, rig.devices(recording_bus, encoder),
                   rig.controllers(ControllerKind::kWeighted), log, telemetry.get(), timing.get());
  loop.record_to(recorder.get());

  // balancerd's set-up of its loop thread, without the priority (a test must not starve the
  // machine): memory locked with the heap kept, the stack prefaulted.
  // Nor the C-state request, which is not what this test is about and would hold the machine's
  // CPUs awake while it runs.
  RtConfig rt = config.rt;
  rt.scheduling = "other";
  rt.cpu = -1;
  rt.cpu_dma_latency_us = -1;
  ASSERT_TRUE(rt.lock_memory) << "the shipped robot locks its memory";
  const RealtimeHold held = enter_realtime(rt, "soak-test", [](const std::string&) {});

  std::array<std::uint64_t, 7> cycles_in_state{};
  std::array<std::uint64_t, kAllControllers.size()> balancing_with{};
  std::uint64_t samples = 0, diagnostics = 0, events = 0, sent = 0, nonzero_duty = 0, recorded = 0;
  std::array<can_frame, SimulatedRobot::kMaxFrames> frames;
  const long faults_before = page_faults();
  ASSERT_GE(faults_before, 0) << "getrusage(RUSAGE_THREAD)";
  test::CountAllocations allocations;
  for (std::uint64_t n = 1; n <= kCycles; ++n) {
    world.step();
    const std::int64_t t = world.time_ns();
    const std::size_t k = world.device_frames(frames);
    for (std::size_t i = 0; i < k; ++i) (void)bus.deliver(frames[i], t);
    for (const Scheduled& s : kSchedule) {
      if (s.cycle != n) continue;
      if (s.estop) {
        telemetry->estop.store(true);
      } else {
        EXPECT_TRUE(telemetry->commands.push(s.command));
      }
    }
    bus.set_now(t);
    loop.cycle(t);
    for (const can_frame& f : bus.sent()) {
      (void)world.on_frame(f);
      ++sent;
    }
    bus.clear_sent();
    nonzero_duty += world.applied_V() != 0.0 ? 1 : 0;
    ++cycles_in_state[static_cast<std::size_t>(loop.state())];
    if (loop.state() == LoopState::kBalancing)
      ++balancing_with[static_cast<std::size_t>(loop.active_controller())];
    for (StateSample s; telemetry->state.pop(s);) ++samples;
    for (DiagnosticsSample d; telemetry->diagnostics.pop(d);) ++diagnostics;
    for (LogRecord e; log.pop(e);) ++events;
    for (RecordEntry e; recorder->pop(e);) ++recorded;
  }
  const std::size_t allocated = allocations.count();
  const long faults_after = page_faults();
  ASSERT_GE(faults_after, 0) << "getrusage(RUSAGE_THREAD)";
  const long faulted = faults_after - faults_before;
  EXPECT_EQ(recorder->dropped(), 0u);
  EXPECT_GT(recorded, 5 * kCycles) << "the cycles' entry points, frames, clock readings, SPI";

  EXPECT_EQ(allocated, 0u) << "heap allocations in " << kCycles << " cycles";
  EXPECT_EQ(faulted, 0) << "page faults in " << kCycles << " cycles";

  // The cycles did what balancerd's do: otherwise the counts above would prove nothing.
  EXPECT_EQ(loop.stats().cycles, kCycles);
  EXPECT_EQ(sent, loop.stats().cycles * 2 + loop.stats().fault_requests)
      << "one command to each motor every cycle, and the fault-code requests";
  for (const ControllerKind k : kAllControllers) {
    EXPECT_GT(balancing_with[static_cast<std::size_t>(k)], 5000u)
        << to_string(k) << " balanced the robot for at least 5 s";
  }
  EXPECT_FALSE(std::isnan(loop.gap_estimate().gap_rad)) << "the gap routine ran its course";
  EXPECT_GE(loop.stats().resumes, 1u) << "the short IMU silence resumed";
  EXPECT_GT(cycles_in_state[static_cast<std::size_t>(LoopState::kFault)], 1000u)
      << "the long IMU silence stopped the motors";
  EXPECT_GT(cycles_in_state[static_cast<std::size_t>(LoopState::kEstop)], 4000u);
  EXPECT_GT(cycles_in_state[static_cast<std::size_t>(LoopState::kDisarmed)], 2000u);
  EXPECT_GE(loop.stats().commands_applied, 8u);
  EXPECT_GT(nonzero_duty, 50000u);
  EXPECT_EQ(samples, kCycles) << "a state sample every cycle, none lost";
  EXPECT_GT(diagnostics, kCycles / 100 - 1) << "diagnostics at 10 Hz";
  EXPECT_GT(events, 10u);
}

}  // namespace
}  // namespace balancer
