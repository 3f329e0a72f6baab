// balancerd's cycle on the in-memory bus (label "unit", in_memory_loop.hpp): stale data stops the
// motors, every cycle sends one command to each motor, a non-finite command is a fault, arming
// and the heartbeat, and a crash still ends with stop frames. The devices' health, what the loop
// publishes and takes, and its allocations are in test_control_loop_*.cpp.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <thread>
#include <vector>

#include "balancer/control/controllers.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/realtime/emergency_stop.hpp"
#include "in_memory_loop.hpp"

namespace balancer {
namespace {

using test::InMemoryLoop;
using test::kMs;
using test::Sent;

TEST(ControlLoop, BalancesWhenFreshAndStopsTheMomentTheImuGoesStale) {
  InMemoryLoop r;
  for (int i = 0; i < 20; ++i) r.cycle();  // nothing fresh yet
  EXPECT_EQ(r.loop->state(), LoopState::kWaiting);
  EXPECT_EQ(r.sent().nonzero, 0);  // only stops while waiting
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.run(1000);  // rt.resume_min_balancing_s: the fault below may resume
  (void)r.sent();
  r.counts = 3000;  // a tilt-free robot whose wheel moved: the controller answers
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.sent().nonzero, 2) << "balancing, the loop drives both motors";
  // Now the IMU falls silent; everything else stays fresh. Its last frames were received one
  // period before the last cycle: the IMU is stale from the cycle that sees it older than
  // devices.imu.timeout_s, and not one cycle later.
  const std::int64_t last_imu = r.now - kMs;
  const std::uint64_t stale_before = r.loop->stats().stale_cycles;  // the waiting ones
  const auto timeout_ns = static_cast<std::int64_t>(std::llround(r.c.devices.imu_timeout_s * 1e9));
  for (int i = 0; i < 60; ++i) {
    r.feed(false);
    r.cycle();
    const Sent s = r.sent();
    const bool stale = r.now - last_imu > timeout_ns;
    EXPECT_EQ(r.loop->state(), stale ? LoopState::kFault : LoopState::kBalancing) << "cycle " << i;
    EXPECT_EQ(s.nonzero, stale ? 0 : 2)
        << (stale ? "a command from stale IMU data, " : "") << "cycle " << i;
  }
  EXPECT_EQ(r.loop->stats().stale_cycles - stale_before,
            60u - static_cast<std::uint64_t>(timeout_ns / kMs - 1));
  r.loop->stop(r.now);
  const Sent s = r.sent();
  EXPECT_EQ(s.to_left, 1);  // the safe stop: zero duty to both
  EXPECT_EQ(s.to_right, 1);
  EXPECT_EQ(s.nonzero, 0);
}

TEST(ControlLoop, AShortFaultResumesBalancingALongOneWaitsForAnArm) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.run(1000);  // rt.resume_min_balancing_s
  // IMU silent for 30 ms: stale after the 4 ms timeout, fresh again well within 100 ms.
  for (int i = 0; i < 30; ++i) {
    r.feed(false);
    r.cycle();
  }
  ASSERT_EQ(r.loop->state(), LoopState::kFault);
  (void)r.sent();
  for (int i = 0; i < 10; ++i) {  // rt.resume_settle_s of fresh data, stops meanwhile
    r.feed(true);
    r.cycle();
    EXPECT_EQ(r.loop->state(), LoopState::kFault);
    EXPECT_EQ(r.sent().nonzero, 0);
  }
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
  EXPECT_EQ(r.loop->stats().resumes, 1u);
  r.run(1000);  // a second of balancing again
  // Silent for 300 ms: beyond rt.fault_resume_s. Fresh and upright again for 5 s, the loop
  // still sends only stops: a robot that was picked up does not drive off by itself.
  for (int i = 0; i < 300; ++i) {
    r.feed(false);
    r.cycle();
  }
  (void)r.sent();
  int nonzero = 0;
  for (int i = 0; i < 5000; ++i) {
    r.feed(true);
    r.counts = static_cast<std::uint16_t>(1000 + i % 7);
    r.cycle();
    const Sent s = r.sent();
    ASSERT_EQ(s.to_left + s.to_right, 2) << "stops every cycle";
    nonzero += s.nonzero;
  }
  EXPECT_EQ(r.loop->state(), LoopState::kFault);
  EXPECT_EQ(nonzero, 0);
  EXPECT_EQ(r.loop->stats().resumes, 1u);
  // The arm is the request: a warm-up, then balancing.
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kArm, ControllerKind::kWeighted}));
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kWarmup);
  EXPECT_EQ(r.sent().nonzero, 0) << "no drive during the warm-up";
  r.warm_up();
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
  // Every transition was an event, with its cause.
  std::vector<LogRecord> events;
  LogRecord e;
  while (r.log.pop(e)) events.push_back(e);
  const auto count = [&](LoopEvent k) {
    return std::count_if(events.begin(), events.end(),
                         [&](const LogRecord& x) { return x.event == k; });
  };
  EXPECT_EQ(count(LoopEvent::kFault), 2);
  EXPECT_EQ(count(LoopEvent::kResumed), 1);
  EXPECT_EQ(count(LoopEvent::kFaultLatched), 1);
  EXPECT_EQ(count(LoopEvent::kBalancing), 2);
  for (const LogRecord& x : events) {
    if (x.event == LoopEvent::kFault) {
      EXPECT_EQ(x.a, kFaultImuStale);
    }
  }
}

// A receive stamp later than now (a clock that went back) is no fresh device.
TEST(ControlLoop, AStampFromTheFutureIsStale) {
  InMemoryLoop r;
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  const std::uint8_t sa = r.c.devices.imu_source_address;
  for (int i = 0; i < 20; ++i) {
    r.feed(false);
    // The IMU's frames carry a stamp 10 s ahead of the bus's now.
    ASSERT_TRUE(r.bus.deliver(j1939::encode_angular_rate(3, sa, {}), r.now + 10'000 * kMs));
    ASSERT_TRUE(
        r.bus.deliver(j1939::encode_acceleration(2, sa, {0.0, 0.0, 9.81}), r.now + 10'000 * kMs));
    r.cycle();
  }
  EXPECT_EQ(r.loop->state(), LoopState::kFault);
}

// A controller whose command is not a number, as a bug or a poisoned estimate would give.
class NanController final : public Controller {
 public:
  ControlOutput step(const ControlInput&) noexcept override {
    return {std::numeric_limits<double>::quiet_NaN(), ControlLaw::kLqr, 0.0};
  }
  void reset() noexcept override {}
};

TEST(ControlLoop, ANonFiniteCommandIsAFaultAndNeverAFrame) {
  InMemoryLoop r(true);
  NanController nan;
  LoopControllers lc = r.rig.controllers(ControllerKind::kWeighted);
  lc.by_kind[static_cast<std::size_t>(ControllerKind::kPid)] = &nan;
  r.loop = std::make_unique<ControlLoop>(r.c, r.rig.devices(r.bus, r.encoder), lc, r.log,
                                         &r.telemetry, &r.timing);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kSelectController, ControllerKind::kPid}));
  (void)r.sent();
  for (int i = 0; i < 100; ++i) {
    r.feed(true);
    r.cycle();
    int duties = 0;
    for (const can_frame& f : r.bus.take_sent()) {
      const auto d = vesc::decode_duty(f);
      if (!d) continue;  // a fault-code request
      ++duties;
      ASSERT_EQ(*d, 0.0) << "cycle " << i << ": only stops";
    }
    ASSERT_EQ(duties, 2) << "cycle " << i;
  }
  EXPECT_EQ(r.loop->state(), LoopState::kFault);
  EXPECT_EQ(r.loop->stats().non_finite, 1u) << "one cycle: after it the fault needs an arm";
}

TEST(ControlLoop, AfterAnAbnormalExitTheLoopStartsDisarmed) {
  InMemoryLoop r(true);
  r.loop->disarm_after_abnormal_exit(r.now);
  (void)r.sent();
  int nonzero = 0;
  for (int i = 0; i < 2000; ++i) {
    r.feed(true);
    r.counts = static_cast<std::uint16_t>(1000 + i % 7);
    r.cycle();
    nonzero += r.sent().nonzero;
  }
  EXPECT_EQ(r.loop->state(), LoopState::kDisarmed);
  EXPECT_EQ(nonzero, 0);
  LogRecord e;
  ASSERT_TRUE(r.log.pop(e));
  EXPECT_EQ(e.event, LoopEvent::kStartedDisarmed);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kArm, ControllerKind::kWeighted}));
  r.warm_up();
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
}

// The lockstep simulator steps its world when both motors have their command for the period,
// and a robot's safety rule wants stops every cycle a state is not balancing: both need exactly
// one command to each motor in every cycle, whatever the state (an e-stop too).
TEST(ControlLoop, EveryCycleSendsExactlyOneCommandToEachMotorInEveryState) {
  InMemoryLoop r(true);
  std::array<int, 7> cycles_in{};
  const auto check = [&](const char* phase) {
    const Sent s = r.sent();
    ++cycles_in[static_cast<std::size_t>(r.loop->state())];
    EXPECT_EQ(s.to_left, 1) << phase;
    EXPECT_EQ(s.to_right, 1) << phase;
    if (r.loop->state() != LoopState::kBalancing) {
      EXPECT_EQ(s.nonzero, 0) << phase;
    }
  };
  for (int i = 0; i < 5; ++i) {
    r.cycle();
    check("waiting");
  }
  for (int i = 0; i < 150; ++i) {
    r.feed(true);
    r.counts = static_cast<std::uint16_t>(3000 + i);
    r.cycle();
    check("warm-up, balancing");
  }
  for (int i = 0; i < 20; ++i) {
    r.feed(false);
    r.cycle();
    check("imu silent");
  }
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kDisarm, ControllerKind::kLqr}));
  for (int i = 0; i < 5; ++i) {
    r.feed(true);
    r.cycle();
    check("disarmed");
  }
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kArm, ControllerKind::kLqr}));
  for (int i = 0; i < 80; ++i) {
    r.feed(true);
    r.cycle();
    check("armed again");
  }
  r.telemetry.estop.store(true);
  for (int i = 0; i < 5; ++i) {
    r.feed(true);
    r.cycle();
    check("e-stop");
  }
  for (const LoopState s : {LoopState::kWaiting, LoopState::kWarmup, LoopState::kBalancing,
                            LoopState::kFault, LoopState::kDisarmed, LoopState::kEstop}) {
    EXPECT_GT(cycles_in[static_cast<std::size_t>(s)], 0) << to_string(s) << " was not visited";
  }
}

// What the loop shows systemd's notifier each cycle: its cycles, its state, and what it has not
// heard from yet. Each left out in turn is named, and only it (the encoder's chip here always
// answers; a silent one is the encoder-stale tests' concern).
TEST(ControlLoop, TheHeartbeatSaysWhatHasNotBeenHeardFrom) {
  const double none = std::nan("");
  struct Case {
    std::uint32_t missing;
    bool imu;
    std::array<double, 2> volts;
    bool answers;
  };
  using namespace unheard;
  for (const Case k :
       {Case{kImuRate | kImuAccel, false, {12.0, 12.0}, true},
        Case{kLeftInput, true, {none, 12.0}, true}, Case{kRightInput, true, {12.0, none}, true},
        Case{kLeftFault | kRightFault, true, {12.0, 12.0}, false}}) {
    InMemoryLoop r(true);
    r.answers = k.answers;
    r.cycle();
    EXPECT_EQ(r.heartbeat.unheard & ~kEncoder, kEveryDevice & ~kEncoder)
        << "nothing on the bus heard before its first frame";
    for (int i = 1; i < 300; ++i) {
      r.feed(k.imu, k.volts);
      r.cycle();
    }
    EXPECT_EQ(r.heartbeat.unheard, k.missing) << std::hex << r.heartbeat.unheard;
    EXPECT_EQ(r.heartbeat.cycles, 300u);
    EXPECT_EQ(r.heartbeat.state, static_cast<std::uint8_t>(LoopState::kWaiting));
  }
  for (const bool with_telemetry : {true, false}) {
    InMemoryLoop r(with_telemetry);
    r.loop->disarm_after_abnormal_exit(r.now);
    r.feed(true);
    r.cycle();
    EXPECT_EQ(r.heartbeat.unheard, 0u) << "disarmed after an abnormal exit too";
    EXPECT_EQ(r.heartbeat.state, static_cast<std::uint8_t>(LoopState::kDisarmed));
    EXPECT_EQ(r.heartbeat.cycles, 1u);
  }
}

TEST(ControlLoop, StartedDisarmedTheLoopNeverDrivesUntilArmed) {
  InMemoryLoop r(true, false);
  (void)r.sent();
  int nonzero = 0;
  for (int i = 0; i < 200; ++i) {
    r.feed(true);
    r.counts = static_cast<std::uint16_t>(3000 + i);
    r.cycle();
    nonzero += r.sent().nonzero;
  }
  EXPECT_EQ(r.loop->state(), LoopState::kDisarmed);
  EXPECT_EQ(nonzero, 0);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kArm, ControllerKind::kLqr}));
  r.warm_up();
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
}

// The shipped rt.arm_timeout_s (30 s): an armed start whose devices never answer is withdrawn,
// said in the log, and the devices answering later change nothing: stops, every cycle.
TEST(ControlLoop, AnArmedStartWhoseDevicesNeverAnswerIsWithdrawn) {
  InMemoryLoop r;
  ASSERT_EQ(r.c.rt.arm_timeout_s, 30.0);
  const int cycles = static_cast<int>(std::lround(r.c.rt.arm_timeout_s * 1e9 / kMs)) + 2;
  for (int i = 0; i < cycles; ++i) r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kDisarmed);
  bool expired = false;
  for (LogRecord e; r.log.pop(e);) expired = expired || e.event == LoopEvent::kArmExpired;
  EXPECT_TRUE(expired) << "ARM_EXPIRED in the log";
  (void)r.sent();
  for (int i = 0; i < 200; ++i) {
    r.feed(true);
    r.cycle();
    const Sent s = r.sent();
    ASSERT_EQ(s.to_left + s.to_right, 2) << "a stop to each motor, cycle " << i;
    ASSERT_EQ(s.nonzero, 0) << "cycle " << i;
  }
  EXPECT_EQ(r.loop->state(), LoopState::kDisarmed);
}

// A controller that drives the motors for 20 cycles, then throws out of its noexcept step:
// the process terminates (a bug, as the handler must survive it).
class ThrowingController final : public Controller {
 public:
  ControlOutput step(const ControlInput&) noexcept override {
    if (++calls_ > 20) std::terminate();  // what a throw escaping a noexcept function does
    return {6.0, ControlLaw::kLqr, 0.0};
  }
  void reset() noexcept override {}

 private:
  int calls_ = 0;
};

// The bus is in memory, its "wire" a socket pair: every frame the loop sends goes down it, and
// the emergency stop writes its frames to the same descriptor, as it does to the CAN socket.
TEST(ControlLoop, AnExceptionInTheLoopStillStopsTheMotors) {
  int wire[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, wire), 0);
  const int big = 4 << 20;
  (void)setsockopt(wire[0], SOL_SOCKET, SO_RCVBUFFORCE, &big, sizeof big);
  (void)setsockopt(wire[1], SOL_SOCKET, SO_SNDBUFFORCE, &big, sizeof big);
  const pid_t child = fork();
  if (child == 0) {
    close(wire[0]);
    InMemoryLoop r(false, true, wire[1]);
    ThrowingController throwing;
    ControlLoop loop(r.c, r.rig.devices(r.bus, r.encoder),
                     LoopControllers{{&throwing, &throwing, &throwing, &throwing, &throwing}},
                     r.log);
    arm_emergency_stop(wire[1], r.rig.left().stop_command(), r.rig.right().stop_command());
    r.loop.reset();
    for (int i = 0; i < 1000; ++i) {
      r.feed(true);
      r.now += kMs;
      r.bus.set_now(r.now);
      loop.cycle(r.now);  // terminates once balancing
    }
    _exit(0);  // not reached
  }
  close(wire[1]);
  std::vector<can_frame> frames;
  std::thread reader([&] {
    can_frame f{};
    while (recv(wire[0], &f, sizeof f, 0) == static_cast<ssize_t>(sizeof f)) frames.push_back(f);
  });
  int status = 0;
  waitpid(child, &status, 0);
  reader.join();  // the child's end closed when it died
  close(wire[0]);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the child should have died of the exception";
  EXPECT_EQ(WTERMSIG(status), SIGABRT);
  std::vector<double> duties;
  for (const can_frame& f : frames) {
    if (const auto d = vesc::decode_duty(f)) duties.push_back(*d);
  }
  ASSERT_GE(duties.size(), 2u);
  EXPECT_EQ(std::count_if(duties.begin(), duties.end(), [](double d) { return d != 0.0; }), 40)
      << "the loop drove both motors for 20 cycles before it died";
  // The last two duty frames are the stops the terminate handler sent.
  EXPECT_EQ(duties[duties.size() - 1], 0.0);
  EXPECT_EQ(duties[duties.size() - 2], 0.0);
  EXPECT_NE(duties[duties.size() - 3], 0.0) << "the stops came after the last drive";
}

}  // namespace
}  // namespace balancer
