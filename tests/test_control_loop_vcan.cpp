// balancerd's cycle on vcan0 (label "vcan"), against frames injected from another socket and the
// simulator's AS5047P model: stale data stops the motors, and the cycle does not allocate.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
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
  std::unique_ptr<Controller> controller;
  LogRing log;
  std::unique_ptr<ControlLoop> loop;

  Rig() {
    c.rt.estimator_warmup_s = 0.05;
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
    controller = make_controller(ControllerKind::kWeighted, c);
    loop = std::make_unique<ControlLoop>(c, LoopDevices{*bus, left, right, imu, encoder},
                                         *controller, log);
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

TEST(ControlLoopVcan, TheCycleMakesNoHeapAllocation) {
  Rig r;
  for (int i = 0; i < 150; ++i) {
    r.feed(true);
    r.cycle();
  }
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  std::size_t allocations = 0;
  for (int i = 0; i < 300; ++i) {
    r.feed(true);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const std::int64_t mono = clock_ns(CLOCK_MONOTONIC);
    const std::int64_t real = clock_ns(CLOCK_REALTIME);
    test::CountAllocations guard;
    r.loop->cycle(mono, real);
    allocations += guard.count();
  }
  EXPECT_EQ(allocations, 0u);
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
    ControlLoop loop(r.c, LoopDevices{*r.bus, r.left, r.right, r.imu, r.encoder}, throwing, r.log);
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
