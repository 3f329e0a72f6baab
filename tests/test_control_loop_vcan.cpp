// balancerd's cycle on vcan0 (label "vcan"), against frames injected from another socket and the
// simulator's AS5047P model: stale data stops the motors, and the cycle does not allocate.
#include <gtest/gtest.h>

#include <numbers>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include "alloc_counter.hpp"
#include "balancer/config/controllers.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/rt/control_loop.hpp"
#include "balancer/rt/cyclic.hpp"
#include "balancer/rt/emergency_stop.hpp"
#include "balancer/sim/as5047p_server.hpp"

namespace balancer {
namespace {

// The simulator's chip model behind the SpiDevice interface.
class ModelSpi final : public SpiDevice {
 public:
  std::uint16_t counts = 1000;
  bool transfer(std::span<const std::uint16_t> tx, std::span<std::uint16_t> rx) noexcept override {
    for (std::size_t i = 0; i < tx.size(); ++i) rx[i] = chip_.exchange(tx[i], counts);
    return true;
  }

 private:
  As5047pModel chip_;
};

struct Rig {
  Config c = load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  VescMotor left{c.devices.left_controller_id};
  VescMotor right{c.devices.right_controller_id};
  J1939Imu imu{c.devices.imu_source_address};
  std::unique_ptr<SocketCanBus> bus;
  std::unique_ptr<SocketCanBus> world;  // the devices' side of the bus
  ModelSpi spi;
  As5047pEncoder encoder{spi};
  std::array<std::unique_ptr<Controller>, 4> controllers;
  LogRing log;
  Telemetry telemetry;
  CyclicStats timing;
  std::unique_ptr<ControlLoop> loop;

  /// With telemetry: the loop publishes into `telemetry` and takes commands from it.
  explicit Rig(bool with_telemetry = false, bool start_armed = true) {
    c.rt.estimator_warmup_s = 0.05;
    c.telemetry.commands_enabled = with_telemetry;
    c.telemetry.start_armed = start_armed;
    CanBusConfig bc;
    bc.interface = "vcan0";
    for (const std::span<const can_filter> f : {left.filters(), right.filters(), imu.filters()}) {
      bc.filters.insert(bc.filters.end(), f.begin(), f.end());
    }
    bus = std::make_unique<SocketCanBus>(bc);
    CanBusConfig wc;
    wc.interface = "vcan0";
    wc.filters = {{CAN_EFF_FLAG, CAN_EFF_FLAG | CAN_RTR_FLAG | 0x1FFFFF00}};  // VESC commands only
    world = std::make_unique<SocketCanBus>(wc);
    LoopControllers lc;
    for (const ControllerKind k : kAllControllers) {
      controllers[static_cast<std::size_t>(k)] = make_controller(k, c);
      lc.by_kind[static_cast<std::size_t>(k)] = controllers[static_cast<std::size_t>(k)].get();
    }
    lc.active = ControllerKind::kWeighted;
    loop = std::make_unique<ControlLoop>(c, LoopDevices{*bus, left, right, imu, encoder}, lc, log,
                                         with_telemetry ? &telemetry : nullptr, &timing);
  }
  void warm_up() {
    for (int i = 0; i < 150 && loop->state() != LoopState::kBalancing; ++i) {
      feed(true);
      spi.counts = static_cast<std::uint16_t>(1000 + (i % 7));
      cycle();
    }
  }
  void feed(bool with_imu) {
    const std::uint8_t sa = c.devices.imu_source_address;
    if (with_imu) {
      (void)world->send(j1939::encode_angular_rate(3, sa, {}));
      (void)world->send(j1939::encode_acceleration(2, sa, {0.0, 0.0, 9.81}));
    }
    (void)world->send(vesc::encode_status1(c.devices.left_controller_id, {}));
    (void)world->send(vesc::encode_status1(c.devices.right_controller_id, {}));
    (void)world->send(vesc::encode_status5(c.devices.left_controller_id, {0, 12.0}));
    (void)world->send(vesc::encode_status5(c.devices.right_controller_id, {0, 12.0}));
  }
  void cycle() {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    loop->cycle(clock_ns(CLOCK_MONOTONIC), clock_ns(CLOCK_REALTIME));
  }
  // Duty commands the loop put on the bus since the last call: count, and how many were not 0.
  std::pair<int, int> commands() {
    std::array<RxFrame, 64> rx;
    int n = 0, nonzero = 0;
    for (std::size_t k; (k = world->receive(rx)) > 0;) {
      for (std::size_t i = 0; i < k; ++i) {
        if (const auto d = vesc::decode_duty(rx[i].frame)) {
          ++n;
          nonzero += *d != 0.0 ? 1 : 0;
        }
      }
    }
    return {n, nonzero};
  }
};

TEST(ControlLoopVcan, BalancesWhenFreshAndStopsTheMomentTheImuGoesStale) {
  Rig r;
  for (int i = 0; i < 20; ++i) r.cycle();  // nothing fresh yet
  EXPECT_EQ(r.loop->state(), LoopState::kWaiting);
  EXPECT_EQ(r.commands().second, 0);  // only stops while waiting
  r.spi.counts = 1000;
  for (int i = 0; i < 150; ++i) {
    r.feed(true);
    r.spi.counts = static_cast<std::uint16_t>(1000 + (i % 7));  // the motor moving a little
    r.cycle();
  }
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.spi.counts = 3000;  // a tilt-free robot whose wheel moved: the LQR answers with a command
  r.feed(true);
  r.cycle();
  EXPECT_GT(r.commands().second, 0) << "balancing, the loop drives the motors";
  // Now the IMU falls silent; everything else stays fresh.
  int nonzero_after_timeout = 0;
  const auto timeout_cycles = static_cast<int>(r.c.devices.imu_timeout_s / 0.001) + 3;
  for (int i = 0; i < 60; ++i) {
    r.feed(false);
    r.cycle();
    const auto [n, nonzero] = r.commands();
    if (i > timeout_cycles) nonzero_after_timeout += nonzero;
  }
  EXPECT_EQ(r.loop->state(), LoopState::kFault);
  EXPECT_EQ(nonzero_after_timeout, 0) << "a command was computed from stale IMU data";
  EXPECT_GT(r.loop->stats().stale_cycles, 40u);
  r.loop->stop(clock_ns(CLOCK_MONOTONIC));
  const auto [n, nonzero] = r.commands();
  EXPECT_EQ(n, 2);  // the safe stop: zero duty to both
  EXPECT_EQ(nonzero, 0);
}

TEST(ControlLoopVcan, AShortFaultResumesBalancingALongOneNeedsAWarmup) {
  Rig r;
  for (int i = 0; i < 150; ++i) {
    r.feed(true);
    r.cycle();
  }
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  // IMU silent for ~30 ms: stale after the 10 ms timeout, fresh again well within 100 ms.
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(30);
  while (std::chrono::steady_clock::now() < until) {
    r.feed(false);
    r.cycle();
  }
  ASSERT_EQ(r.loop->state(), LoopState::kFault);
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
  EXPECT_EQ(r.loop->stats().resumes, 1u);
  // Silent for 300 ms: beyond rt.fault_resume_s, the loop warms up again before it drives.
  const auto long_until = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
  while (std::chrono::steady_clock::now() < long_until) {
    r.feed(false);
    r.cycle();
  }
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kWarmup);
  EXPECT_EQ(r.loop->stats().resumes, 1u);
  (void)r.commands();
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.commands().second, 0) << "no drive during the warm-up";
}

TEST(ControlLoopVcan, TheCycleMakesNoHeapAllocationAlsoWithTelemetryAndCommands) {
  Rig r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  std::size_t allocations = 0;
  for (int i = 0; i < 300; ++i) {
    r.feed(true);
    if (i % 50 == 0) {  // a controller switch now and then, applied inside the measured cycle
      ASSERT_TRUE(r.telemetry.commands.push(
          {CommandKind::kSelectController, kAllControllers[static_cast<std::size_t>(i / 50 % 4)]}));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const std::int64_t mono = clock_ns(CLOCK_MONOTONIC);
    const std::int64_t real = clock_ns(CLOCK_REALTIME);
    test::CountAllocations guard;
    r.loop->cycle(mono, real);
    allocations += guard.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
  EXPECT_EQ(r.loop->stats().commands_applied, 6u);
  StateSample s;
  std::uint64_t samples = 0;
  while (r.telemetry.state.pop(s)) ++samples;
  EXPECT_GT(samples, 300u) << "a state sample every cycle";
}

// The state a subscriber sees is what the loop did: the sequence is consecutive, the duty in the
// sample is the one on the bus, and a ring nobody drains keeps the newest samples.
TEST(ControlLoopVcan, StateSamplesMatchTheBusAndAFullRingKeepsTheNewest) {
  Rig r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.telemetry.state_decimation = 1;
  StateSample s;
  while (r.telemetry.state.pop(s)) {
  }
  const std::uint64_t dropped_before = r.telemetry.state.dropped();
  (void)r.commands();
  r.spi.counts = 3000;  // the wheel moved: a non-zero command
  r.feed(true);
  r.cycle();
  std::array<RxFrame, 64> rx;
  std::vector<double> duties;
  for (std::size_t k; (k = r.world->receive(rx)) > 0;) {
    for (std::size_t i = 0; i < k; ++i) {
      if (const auto d = vesc::decode_duty(rx[i].frame)) duties.push_back(*d);
    }
  }
  ASSERT_EQ(duties.size(), 2u);
  ASSERT_TRUE(r.telemetry.state.pop(s));
  EXPECT_EQ(s.loop_state, static_cast<std::uint8_t>(LoopState::kBalancing));
  EXPECT_NE(s.duty_left, 0.0);
  // VESC duty frames carry 1e-5 steps; left is VESC 1, right VESC 2, sent in that order.
  EXPECT_NEAR(s.duty_left, duties[0], 1e-5);
  EXPECT_NEAR(s.duty_right, duties[1], 1e-5);
  EXPECT_NEAR(s.voltage_cmd_V, s.duty_left * s.battery_V, 1e-9);
  EXPECT_DOUBLE_EQ(s.battery_V, 12.0);
  const std::uint64_t first = s.sequence + 1;
  const std::size_t n = decltype(r.telemetry.state)::capacity() + 40;
  for (std::size_t i = 0; i < n; ++i) {
    r.feed(true);
    r.loop->cycle(clock_ns(CLOCK_MONOTONIC), clock_ns(CLOCK_REALTIME));
  }
  std::uint64_t expected = first + 40;  // the 40 oldest were overwritten
  std::size_t got = 0;
  while (r.telemetry.state.pop(s)) {
    EXPECT_EQ(s.sequence, expected++);
    ++got;
  }
  EXPECT_EQ(got, decltype(r.telemetry.state)::capacity());
  EXPECT_EQ(r.telemetry.state.dropped() - dropped_before, 40u);
  DiagnosticsSample g;
  std::uint64_t diagnostics = 0, last_cycles = 0;
  while (r.telemetry.diagnostics.pop(g)) {
    ++diagnostics;
    EXPECT_EQ(g.cycles % 100, 0u);
    EXPECT_GT(g.cycles, last_cycles);
    last_cycles = g.cycles;
  }
  // One every 100 cycles, the newest 8 kept.
  EXPECT_EQ(diagnostics, std::min<std::uint64_t>(8, r.loop->stats().cycles / 100));
  EXPECT_EQ(g.cycles, last_cycles);
  EXPECT_GE(g.imu_age_s, 0.0);
  EXPECT_LT(g.imu_age_s, 0.01);
  EXPECT_EQ(g.encoder_failures, 0u);
  EXPECT_GT(g.can_rx_frames, 0u);
}

TEST(ControlLoopVcan, CommandsSwitchTheControllerLiveAndEstopLatchesUntilArmed) {
  Rig r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  ASSERT_EQ(r.loop->active_controller(), ControllerKind::kWeighted);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kSelectController, ControllerKind::kLqr}));
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->active_controller(), ControllerKind::kLqr);
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing) << "switching does not interrupt balancing";
  StateSample s, last;
  while (r.telemetry.state.pop(s)) last = s;
  EXPECT_EQ(last.controller, static_cast<std::uint8_t>(ControllerKind::kLqr));
  EXPECT_EQ(last.law, static_cast<std::uint8_t>(ControlLaw::kLqr));
  // E-stop: zero duty from the next cycle on, whatever the devices say, until armed.
  r.telemetry.estop.store(true);
  (void)r.commands();
  int nonzero = 0;
  for (int i = 0; i < 100; ++i) {
    r.feed(true);
    r.spi.counts = static_cast<std::uint16_t>(3000 + i);
    r.cycle();
    nonzero += r.commands().second;
  }
  EXPECT_EQ(r.loop->state(), LoopState::kEstop);
  EXPECT_EQ(nonzero, 0);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kDisarm, ControllerKind::kLqr}));
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kEstop) << "disarm does not clear an e-stop";
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kArm, ControllerKind::kLqr}));
  r.warm_up();
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
  EXPECT_EQ(r.loop->active_controller(), ControllerKind::kLqr);
}

// A controller selected live holds the robot where it is: one that took over with the wheel far
// from where balancing began would otherwise drive it back (LQR wheel gain about 6 V/rad),
// which toppled the simulated robot after such a switch in the DDS end-to-end test.
TEST(ControlLoopVcan, ASelectedControllerHoldsTheRobotWhereItIs) {
  Rig r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.feed(true);
  r.cycle();  // the first balancing step: the wheel's origin is set here
  const double start = r.loop->estimate().wheel_rad;
  // The robot rolls upright by 3 motor turns (1.05 rad of wheel at 18:1) along a smooth
  // (half-cosine) profile over 1 s, so that the estimator is hardly shaken, then stands.
  const std::uint32_t from = r.spi.counts;
  for (int i = 1; i <= 1300; ++i) {
    const double x = std::min(i, 1000) / 1000.0;
    const auto counts = static_cast<std::uint32_t>(
        from + std::lround(3 * 16384 * (1.0 - std::cos(std::numbers::pi * x)) / 2.0));
    r.spi.counts = static_cast<std::uint16_t>(counts & 0x3FFF);
    r.feed(true);
    r.cycle();
  }
  ASSERT_GT(std::abs(r.loop->estimate().wheel_rad - start), 1.0);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kSelectController, ControllerKind::kLqr}));
  const GainRow K = lqr_design(r.c).K;
  const double limit = r.c.control.voltage_limit_V;
  double origin = 0.0;
  for (int i = 0; i < 5; ++i) {
    r.feed(true);
    r.cycle();
    ASSERT_EQ(r.loop->active_controller(), ControllerKind::kLqr);
    const EstimatedState& e = r.loop->estimate();
    if (i == 0) origin = e.wheel_rad;  // the cycle that applied the command
    StateSample s, last;
    while (r.telemetry.state.pop(s)) last = s;
    // u = -K x (sec. IV.A), limited, with the wheel measured from where the switch found it ...
    const double hold = -(K(0) * e.tilt_rad + K(1) * e.tilt_rate_rad_s +
                          K(2) * (e.wheel_rad - origin) + K(3) * e.wheel_rate_rad_s);
    EXPECT_NEAR(last.voltage_cmd_V, std::clamp(hold, -limit, limit), 1e-6) << "cycle " << i;
    // ... not from where balancing began, which would command K_wheel * 1.05 rad (~6 V) more.
    const double back = hold - K(2) * (origin - start);
    EXPECT_GT(std::abs(std::clamp(back, -limit, limit) - std::clamp(hold, -limit, limit)), 3.0)
        << "cycle " << i << ": the test cannot tell holding from driving back";
  }
}

TEST(ControlLoopVcan, StartedDisarmedTheLoopNeverDrivesUntilArmed) {
  Rig r(true, false);
  (void)r.commands();
  int nonzero = 0;
  for (int i = 0; i < 200; ++i) {
    r.feed(true);
    r.spi.counts = static_cast<std::uint16_t>(3000 + i);
    r.cycle();
    nonzero += r.commands().second;
  }
  EXPECT_EQ(r.loop->state(), LoopState::kDisarmed);
  EXPECT_EQ(nonzero, 0);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kArm, ControllerKind::kLqr}));
  r.warm_up();
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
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

TEST(ControlLoopVcan, AnExceptionInTheLoopStillStopsTheMotors) {
  CanBusConfig wc;
  wc.interface = "vcan0";
  wc.filters = {{CAN_EFF_FLAG, CAN_EFF_FLAG | CAN_RTR_FLAG | 0x1FFFFF00}};
  SocketCanBus observer(wc);
  const pid_t child = fork();
  if (child == 0) {
    Rig r;
    ThrowingController throwing;
    ControlLoop loop(r.c, LoopDevices{*r.bus, r.left, r.right, r.imu, r.encoder},
                     LoopControllers{{&throwing, &throwing, &throwing, &throwing}}, r.log);
    arm_emergency_stop(r.bus->fd(), r.left.stop_command(), r.right.stop_command());
    r.loop.reset();
    for (int i = 0; i < 1000; ++i) {
      r.feed(true);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      loop.cycle(clock_ns(CLOCK_MONOTONIC), clock_ns(CLOCK_REALTIME));  // terminates once balancing
    }
    _exit(0);  // not reached
  }
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the child should have died of the exception";
  EXPECT_EQ(WTERMSIG(status), SIGABRT);
  // The last two duty frames on the bus are the stops the terminate handler sent.
  std::array<RxFrame, 64> rx;
  std::vector<double> duties;
  for (std::size_t k; (k = observer.receive(rx)) > 0;) {
    for (std::size_t i = 0; i < k; ++i) {
      if (const auto d = vesc::decode_duty(rx[i].frame)) duties.push_back(*d);
    }
  }
  ASSERT_GE(duties.size(), 2u);
  EXPECT_GT(std::count_if(duties.begin(), duties.end(), [](double d) { return d != 0.0; }), 20)
      << "the loop drove the motors before it died";
  EXPECT_EQ(duties[duties.size() - 1], 0.0);
  EXPECT_EQ(duties[duties.size() - 2], 0.0);
}

}  // namespace
}  // namespace balancer
