// balancerd's cycle on the in-memory bus (label "unit"): frames delivered with the receive times
// the test chooses, the simulator's AS5047P model behind the SPI interface, time passed in. Stale
// data stops the motors, every cycle sends one command to each motor, commands act, the cycle
// does not allocate, and a crash still ends with stop frames.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <thread>

#include "balancer/config/config.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/vesc_motor.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/realtime/emergency_stop.hpp"
#include "balancer/rt/recording/recording.hpp"
#include "balancer/rt/rig/rig.hpp"
#include "balancer/sim/chip_spi.hpp"
#include "support/alloc_counter.hpp"

namespace balancer {
namespace {

constexpr std::int64_t kMs = 1000000;

InMemoryCanBusConfig bus_for(const Rig& rig, int mirror_fd = -1) {
  InMemoryCanBusConfig bc;
  bc.filters = rig.filters();  // the loop's own, as balancerd's
  bc.mirror_fd = mirror_fd;
  return bc;
}

// The duty commands of one cycle, read back from the frames as a VESC would decode them.
struct Sent {
  int to_left = 0, to_right = 0, nonzero = 0;
  std::vector<double> duties;  // in bus order
};

// The loop on the rig, the in-memory bus and the chip's model.
struct InMemoryLoop {
  Config c = load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  Rig rig{c};
  InMemoryCanBus bus;
  std::uint16_t counts = 1000;  // the encoder's angle within the turn
  ChipSpi spi{[this] { return counts; }};
  As5047pEncoder encoder{spi};
  LogRing log;
  Telemetry telemetry;
  CyclicStats timing;
  LoopHeartbeat heartbeat;
  std::unique_ptr<ControlLoop> loop;
  std::int64_t now = 1000 * kMs;  // both the loop's clock and the bus's

  /// With telemetry: the loop publishes into `telemetry` and takes commands from it.
  explicit InMemoryLoop(bool with_telemetry = false, bool start_armed = true, int mirror_fd = -1)
      : bus(bus_for(rig, mirror_fd)) {
    c.rt.estimator_warmup_s = 0.05;
    c.telemetry.commands_enabled = with_telemetry;
    c.telemetry.start_armed = start_armed;
    loop = std::make_unique<ControlLoop>(
        c, rig.devices(bus, encoder), rig.controllers(ControllerKind::kWeighted), log,
        with_telemetry ? &telemetry : nullptr, &timing, &heartbeat);
    bus.set_now(now);
  }
  // What each VESC reports: its fault code (answered every cycle unless `answers` is off: the
  // loop takes an answer whether or not it asked) and its FETs' temperature (STATUS_4).
  std::array<std::uint8_t, 2> fault_codes{};
  std::array<double, 2> fet_C{35.0, 35.0};
  bool answers = true;

  /// What the devices send, received now: the IMU's two PGNs (if with_imu) and both VESCs'
  /// STATUS, STATUS_4, STATUS_5 (12 V) and fault-code answer.
  void feed(bool with_imu) { feed(with_imu, {12.0, 12.0}); }
  /// The same with each VESC's STATUS_5 input voltage (NaN: no STATUS_5 from it).
  void feed(bool with_imu, std::array<double, 2> input_V) {
    const std::uint8_t sa = c.devices.imu_source_address;
    if (with_imu) {
      ASSERT_TRUE(bus.deliver(j1939::encode_angular_rate(3, sa, {}), now));
      ASSERT_TRUE(bus.deliver(j1939::encode_acceleration(2, sa, {0.0, 0.0, 9.81}), now));
    }
    const std::uint8_t ids[2] = {c.devices.left_controller_id, c.devices.right_controller_id};
    for (int i = 0; i < 2; ++i) {
      ASSERT_TRUE(bus.deliver(vesc::encode_status1(ids[i], {}), now));
      ASSERT_TRUE(bus.deliver(vesc::encode_status4(ids[i], {fet_C[i], 30.0, 0.0, 0.0}), now));
      if (!std::isnan(input_V[i])) {
        ASSERT_TRUE(bus.deliver(vesc::encode_status5(ids[i], {0, input_V[i]}), now));
      }
      if (answers) {
        ASSERT_TRUE(
            bus.deliver(vesc::encode_fault_reply(ids[i], c.devices.host_id, fault_codes[i]), now));
      }
    }
  }
  /// One period later, one cycle.
  void cycle() {
    now += kMs;
    bus.set_now(now);
    loop->cycle(now);
  }
  /// n cycles, every device fresh, the robot still.
  void run(int n) {
    for (int i = 0; i < n; ++i) {
      feed(true);
      cycle();
    }
  }
  void warm_up() {
    for (int i = 0; i < 150 && loop->state() != LoopState::kBalancing; ++i) {
      feed(true);
      counts = static_cast<std::uint16_t>(1000 + (i % 7));
      cycle();
    }
  }
  /// Everything sent since the last call.
  Sent sent() {
    Sent s;
    for (const can_frame& f : bus.take_sent()) {
      const auto a = vesc::address_of(f);
      const auto d = vesc::decode_duty(f);
      if (!a || !d) continue;
      s.to_left += a->controller_id == c.devices.left_controller_id ? 1 : 0;
      s.to_right += a->controller_id == c.devices.right_controller_id ? 1 : 0;
      s.nonzero += *d != 0.0 ? 1 : 0;
      s.duties.push_back(*d);
    }
    return s;
  }
};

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

// Each VESC's own battery reading decides its duty, and one that is missing, old or implausible
// is a fault naming that driver: averaging both once let a silent STATUS_5 halve the voltage
// and double the loop gain.
TEST(ControlLoop, EachDriversBatteryReadingIsCheckedAndUsedForItsOwnDuty) {
  InMemoryLoop r;
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  (void)r.sent();
  r.counts = 3000;  // the wheel moved: a command
  r.feed(true, {12.0, 10.0});
  r.cycle();
  const Sent s = r.sent();
  ASSERT_EQ(s.duties.size(), 2u);
  ASSERT_NE(s.duties[0], 0.0);
  // u = duty * V on each side (signs: left +1, right -1 in the shipped file).
  EXPECT_NEAR(s.duties[0] * 12.0, -s.duties[1] * 10.0, 1e-4) << "the same volts from each";
  struct Case {
    std::array<double, 2> volts;
    std::uint32_t cause;
  };
  for (const Case c : {Case{{12.0, 8.9}, kFaultRightBattery}, Case{{13.1, 12.0}, kFaultLeftBattery},
                       Case{{12.0, std::nan("")}, kFaultRightBattery}}) {
    InMemoryLoop q;
    q.warm_up();
    ASSERT_EQ(q.loop->state(), LoopState::kBalancing);
    LogRecord e;
    while (q.log.pop(e)) {
    }
    // A missing STATUS_5 is noticed once the last one is 3 of its periods old (300 ms).
    for (int i = 0; i < 400 && q.loop->state() == LoopState::kBalancing; ++i) {
      q.feed(true, c.volts);
      q.cycle();
    }
    EXPECT_EQ(q.loop->state(), LoopState::kFault);
    bool named = false;
    while (q.log.pop(e)) named = named || (e.event == LoopEvent::kFault && e.a == c.cause);
    EXPECT_TRUE(named) << "the fault names the driver";
  }
}

// The drivers' health: both asked for their fault code at devices.motors.fault_poll_hz (10 Hz: once
// per 100 cycles, from the first, before that cycle's commands). A code, or FETs above
// fet_temp_max_C, is a fault naming the driver that only an arm clears; no answer for 3 poll
// periods is a stale driver.
TEST(ControlLoop, EachDriverIsAskedForItsFaultCodeAndItsOwnFaultLatches) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  (void)r.bus.take_sent();
  std::vector<int> asked_at[2];
  for (int i = 0; i < 400; ++i) {
    r.feed(true);
    r.cycle();
    const std::vector<can_frame> sent = r.bus.take_sent();
    for (std::size_t k = 0; k < sent.size(); ++k) {
      for (int side = 0; side < 2; ++side) {
        const std::uint8_t id =
            side == 0 ? r.c.devices.left_controller_id : r.c.devices.right_controller_id;
        const auto host = vesc::decode_fault_request(sent[k], id);
        if (!host) continue;
        EXPECT_EQ(*host, r.c.devices.host_id);
        EXPECT_EQ(k, static_cast<std::size_t>(side)) << "the requests go out before the commands";
        asked_at[side].push_back(i);
      }
    }
  }
  ASSERT_EQ(asked_at[0].size(), 4u) << "10 Hz for 400 cycles of 1 ms";
  ASSERT_EQ(asked_at[1].size(), 4u);
  for (std::size_t k = 1; k < 4; ++k) {
    EXPECT_EQ(asked_at[0][k] - asked_at[0][k - 1], 100);
    EXPECT_EQ(asked_at[1][k] - asked_at[1][k - 1], 100);
  }
  EXPECT_EQ(asked_at[1], asked_at[0]) << "both in the same cycle";

  LogRecord e;
  while (r.log.pop(e)) {
  }
  r.fault_codes[1] = 4;  // FAULT_CODE_ABS_OVER_CURRENT
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kFault) << "the cycle the answer arrives in";
  EXPECT_EQ(r.sent().nonzero, 0);
  bool told = false, named = false;
  while (r.log.pop(e)) {
    told = told || (e.event == LoopEvent::kDriverFault && e.a == 1 && e.x == 4.0);
    named = named || (e.event == LoopEvent::kFault && e.a == kFaultRightDriver && e.x == 0.0);
  }
  EXPECT_TRUE(told) << "the driver and its code";
  EXPECT_TRUE(named) << "a fault naming the right driver, one that needs an arm";
  r.fault_codes[1] = 0;
  r.run(500);
  EXPECT_EQ(r.loop->state(), LoopState::kFault) << "cleared by the driver, not by itself";
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kArm, ControllerKind::kWeighted}));
  r.warm_up();
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);

  r.fet_C[0] = 80.5;  // fet_temp_max_C is 80
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kFault);
  named = false;
  while (r.log.pop(e)) {
    named = named || (e.event == LoopEvent::kFault && e.a == kFaultLeftOverTemp);
  }
  EXPECT_TRUE(named);
  EXPECT_EQ(r.loop->stats().fault_causes, kFaultRightDriver | kFaultLeftOverTemp);

  // Colder than fet_temp_min_C (-30 C) is a sensor gone wrong, not a cool driver.
  r.fet_C[0] = 25.0;
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kArm, ControllerKind::kWeighted}));
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.fet_C[1] = -29.5;
  r.run(200);
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing) << "cold, but within the sensor's range";
  r.fet_C[1] = -30.5;
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kFault);
  EXPECT_EQ(r.loop->stats().fault_causes,
            kFaultRightDriver | kFaultLeftOverTemp | kFaultRightTempSensor)
      << "named as the sensor, not as heat";
}

TEST(ControlLoop, ADriverThatNeverAnswersItsFaultCodeIsStale) {
  InMemoryLoop r;
  r.answers = false;
  for (int i = 0; i < 2000; ++i) {
    r.feed(true);
    r.cycle();
    ASSERT_EQ(r.sent().nonzero, 0) << "no balancing without knowing the drivers' health";
  }
  EXPECT_EQ(r.loop->state(), LoopState::kWaiting);
  r.answers = true;
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.run(1000);
  r.answers = false;
  int cycles = 0;
  for (; cycles < 1000 && r.loop->state() == LoopState::kBalancing; ++cycles) {
    r.feed(true);
    r.cycle();
  }
  EXPECT_EQ(r.loop->state(), LoopState::kFault);
  EXPECT_GT(cycles, 200) << "the last answer is 3 poll periods (300 ms) old";
  EXPECT_LE(cycles, 301);
  EXPECT_EQ(r.loop->stats().fault_causes & (kFaultLeftHealthStale | kFaultRightHealthStale),
            kFaultLeftHealthStale | kFaultRightHealthStale);
}

// What is ignored is counted, and the count reaches the diagnostics topic, not only the summary.
TEST(ControlLoop, IgnoredFramesAndRejectedRepliesReachTheDiagnostics) {
  InMemoryLoop r(true);
  for (int i = 0; i < 100; ++i) {
    r.feed(true);
    can_frame unknown{};
    // A VESC STATUS_2 (packet 14) of the left motor: it passes the receive filter, and no
    // driver here reads it.
    unknown.can_id = CAN_EFF_FLAG | (14u << 8) | r.c.devices.left_controller_id;
    unknown.len = 8;
    ASSERT_TRUE(r.bus.deliver(unknown, r.now));
    // A STATUS of the right motor cut to 5 bytes, an ARI cut to 4: theirs, and unusable.
    can_frame short_status = vesc::encode_status1(r.c.devices.right_controller_id, {});
    short_status.len = 5;
    ASSERT_TRUE(r.bus.deliver(short_status, r.now));
    can_frame short_rate = j1939::encode_angular_rate(3, r.c.devices.imu_source_address, {});
    short_rate.len = 4;
    ASSERT_TRUE(r.bus.deliver(short_rate, r.now));
    r.cycle();
  }
  DiagnosticsSample g, last;
  bool any = false;
  while (r.telemetry.diagnostics.pop(g)) {
    last = g;
    any = true;
  }
  ASSERT_TRUE(any);
  EXPECT_EQ(last.unknown_frames, last.cycles) << "one per cycle, counted up to the sample";
  EXPECT_EQ(last.unknown_frames, r.loop->stats().unknown_frames);
  EXPECT_EQ(last.motor_rejected_frames, last.cycles);
  EXPECT_EQ(last.imu_rejected_frames, last.cycles);
}

// vcan has no bus-off; an error frame on the in-memory bus has the kernel's layout. Bus-off
// longer than a resume allows is a fault that needs an arm, and no arm starts a bus-off robot.
TEST(ControlLoop, BusOffIsAFaultThatNeedsAnArm) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  can_frame off{};
  off.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  off.len = CAN_ERR_DLC;
  ASSERT_TRUE(r.bus.deliver(off, r.now));
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kFault);
  EXPECT_EQ(r.sent().nonzero, 0);
  bool named = false;
  LogRecord e;
  while (r.log.pop(e)) named = named || (e.event == LoopEvent::kFault && e.a == kFaultCanBusOff);
  EXPECT_TRUE(named);
  r.run(200);  // still bus-off: beyond rt.fault_resume_s
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kArm, ControllerKind::kWeighted}));
  for (int i = 0; i < 500; ++i) {
    r.feed(true);
    r.cycle();
    ASSERT_EQ(r.sent().nonzero, 0) << "armed, but the bus is off: no warm-up, no drive";
  }
  EXPECT_EQ(r.loop->state(), LoopState::kWaiting);
  can_frame restarted{};
  restarted.can_id = CAN_ERR_FLAG | CAN_ERR_RESTARTED;
  restarted.len = CAN_ERR_DLC;
  ASSERT_TRUE(r.bus.deliver(restarted, r.now));
  r.warm_up();  // the bus back: the arm given while it was off holds, a warm-up first
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
}

// The CAN interface down or gone (SocketCanBus reopens it; here the in-memory bus says so): a
// fault naming it; back after longer than a resume allows, the robot waits for an arm.
TEST(ControlLoop, ACanLinkDownIsAFaultAndAfterItComesBackAnArmIsNeeded) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.run(1000);
  LogRecord e;
  while (r.log.pop(e)) {
  }
  (void)r.bus.take_sent();
  r.bus.set_link_up(false);
  r.feed(true);
  r.cycle();
  EXPECT_EQ(r.loop->state(), LoopState::kFault);
  EXPECT_TRUE(r.bus.take_sent().empty()) << "nothing leaves a bus that is down";
  bool down = false, named = false;
  while (r.log.pop(e)) {
    down = down || (e.event == LoopEvent::kCanLink && e.a == 0);
    named = named || (e.event == LoopEvent::kFault && e.a == kFaultCanLinkDown);
  }
  EXPECT_TRUE(down);
  EXPECT_TRUE(named);
  r.run(300);  // longer than rt.fault_resume_s
  r.bus.set_link_up(true);
  r.run(200);
  EXPECT_EQ(r.loop->state(), LoopState::kFault) << "back, but not balancing by itself";
  EXPECT_EQ(r.sent().nonzero, 0);
  bool up = false;
  while (r.log.pop(e)) up = up || (e.event == LoopEvent::kCanLink && e.a == 1);
  EXPECT_TRUE(up);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kArm, ControllerKind::kWeighted}));
  r.warm_up();
  EXPECT_EQ(r.loop->state(), LoopState::kBalancing);
  DiagnosticsSample g, last;
  while (r.telemetry.diagnostics.pop(g)) last = g;
  EXPECT_EQ(last.can_link_downs, 1u);
  EXPECT_EQ(last.can_reopens, 1u);
}

// The bus as SocketCanBus finds an interface that went down between a cycle's receive and its
// sends: the first send fails and the link is down from there.
class LinkGoesOnSend final : public CanBus {
 public:
  explicit LinkGoesOnSend(InMemoryCanBus& inner) : inner_(inner) {}
  bool armed = false;
  std::size_t receive(std::span<RxFrame> out) noexcept override { return inner_.receive(out); }
  bool send(const can_frame& f) noexcept override {
    if (armed) {
      armed = false;
      inner_.set_link_up(false);
    }
    return inner_.send(f);
  }
  [[nodiscard]] std::int64_t now_ns() const noexcept override { return inner_.now_ns(); }
  [[nodiscard]] const CanCounters& counters() const noexcept override { return inner_.counters(); }
  [[nodiscard]] const CanErrorState& errors() const noexcept override { return inner_.errors(); }
  [[nodiscard]] const BusLoadMeter& load() const noexcept override { return inner_.load(); }
  [[nodiscard]] bool link_up() const noexcept override { return inner_.link_up(); }

 private:
  InMemoryCanBus& inner_;
};

// However the loop finds the link gone, in its receive or in a send, the CAN_LINK event comes
// before the FAULT that names it (an operator reads the cause first).
TEST(ControlLoop, ALinkFoundGoneByASendIsNamedBeforeItsFault) {
  InMemoryLoop r(true);
  LinkGoesOnSend bus(r.bus);
  r.loop = std::make_unique<ControlLoop>(r.c, r.rig.devices(bus, r.encoder),
                                         r.rig.controllers(ControllerKind::kWeighted), r.log,
                                         &r.telemetry, &r.timing);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  // Up to the cycle before a fault-code request (every 100 cycles from the first).
  while (r.loop->stats().cycles % 100 != 0) r.run(1);
  LogRecord e;
  while (r.log.pop(e)) {
  }
  bus.armed = true;
  r.run(1);
  std::vector<LoopEvent> events;
  while (r.log.pop(e)) events.push_back(e.event);
  const auto link = std::find(events.begin(), events.end(), LoopEvent::kCanLink);
  const auto fault = std::find(events.begin(), events.end(), LoopEvent::kFault);
  ASSERT_NE(link, events.end());
  ASSERT_NE(fault, events.end()) << "a link that went is a fault";
  EXPECT_LT(link, fault);
}

// The tilt filter skips its accelerometer correction while the body accelerates (|f| far from g,
// estimation.kalman.accel_gate_mps2): counted, and the count reaches the diagnostics, across the
// estimator's resets too.
TEST(ControlLoop, GatedKalmanUpdatesAreCountedInTheDiagnostics) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  const std::uint64_t before = r.loop->estimator().gated_updates();
  const std::uint64_t load_before = r.loop->estimator().load_gated_updates();
  const std::uint8_t sa = r.c.devices.imu_source_address;
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(r.bus.deliver(j1939::encode_angular_rate(3, sa, {}), r.now));
    ASSERT_TRUE(r.bus.deliver(j1939::encode_acceleration(2, sa, {0.0, 0.0, 13.0}), r.now));
    r.feed(false);
    r.cycle();
  }
  EXPECT_EQ(r.loop->estimator().gated_updates() - before, 20u) << "|f| = 13 m/s^2: each cycle";
  EXPECT_EQ(r.loop->estimator().load_gated_updates() - load_before, 20u) << "and the load side's";
  r.run(100);
  DiagnosticsSample g, last;
  while (r.telemetry.diagnostics.pop(g)) last = g;
  EXPECT_EQ(last.kalman_gated_updates, r.loop->estimator().gated_updates());
  EXPECT_GE(last.kalman_gated_updates, 20u);
  EXPECT_EQ(last.load_kalman_gated_updates, r.loop->estimator().load_gated_updates());
  EXPECT_GE(last.load_kalman_gated_updates, 20u);
}

// However short: an interface that bounced for one cycle (a controller reset, a cable) is
// still a fault that needs an arm, not a stale spell that resumes by itself.
TEST(ControlLoop, ACanLinkThatBouncesForOneCycleStillNeedsAnArm) {
  InMemoryLoop r;
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.run(1000);
  (void)r.sent();
  r.bus.set_link_up(false);
  r.feed(true);
  r.cycle();
  r.bus.set_link_up(true);
  r.run(500);
  EXPECT_EQ(r.loop->state(), LoopState::kFault);
  EXPECT_EQ(r.sent().nonzero, 0);
  EXPECT_EQ(r.loop->stats().resumes, 0u);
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

// The gap routine's cycles too: load-lqr selected, a second of it, the routine asked for; 2 s of
// its dither (8 of the identifier's 1000-sample analyses) counted.
TEST(ControlLoop, TheGapRoutinesCyclesMakeNoHeapAllocation) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  ASSERT_TRUE(
      r.telemetry.commands.push({CommandKind::kSelectController, ControllerKind::kLoadLqr}));
  std::size_t allocations = 0;
  for (int i = 0; i < 3200; ++i) {
    r.feed(true);
    if (i == 1100) {
      ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kIdentifyGap}));
    }
    r.now += kMs;
    r.bus.set_now(r.now);
    test::CountAllocations guard;
    r.loop->cycle(r.now);
    if (i > 1100) allocations += guard.count();
  }
  EXPECT_TRUE(r.loop->gap_routine_running()) << "the routine ran through the counted cycles";
  EXPECT_EQ(allocations, 0u);
}

TEST(ControlLoop, TheCycleMakesNoHeapAllocationAlsoWithTelemetryAndCommands) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  std::size_t allocations = 0;
  for (int i = 0; i < 300; ++i) {
    r.feed(true);
    if (i % 50 == 0) {  // a controller switch now and then, applied inside the measured cycle
      ASSERT_TRUE(r.telemetry.commands.push(
          {CommandKind::kSelectController, kAllControllers[static_cast<std::size_t>(i / 50 % 4)]}));
    }
    r.now += kMs;
    r.bus.set_now(r.now);
    test::CountAllocations guard;
    r.loop->cycle(r.now);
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
TEST(ControlLoop, StateSamplesMatchTheBusAndAFullRingKeepsTheNewest) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.telemetry.state_decimation = 1;
  StateSample s;
  while (r.telemetry.state.pop(s)) {
  }
  const std::uint64_t dropped_before = r.telemetry.state.dropped();
  (void)r.sent();
  r.counts = 3000;  // the wheel moved: a non-zero command
  r.feed(true);
  r.cycle();
  const std::vector<double> duties = r.sent().duties;
  ASSERT_EQ(duties.size(), 2u);
  ASSERT_TRUE(r.telemetry.state.pop(s));
  EXPECT_EQ(s.loop_state, static_cast<std::uint8_t>(LoopState::kBalancing));
  EXPECT_EQ(s.stamp_ns, r.now);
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
    r.cycle();
  }
  EXPECT_EQ(r.telemetry.state.backlog(), decltype(r.telemetry.state)::capacity() + 40);
  std::uint64_t expected = first + 40;  // the 40 oldest were overwritten
  std::size_t got = 0;
  while (r.telemetry.state.pop(s)) {
    EXPECT_EQ(s.sequence, expected++);
    ++got;
  }
  EXPECT_EQ(got, decltype(r.telemetry.state)::capacity());
  EXPECT_EQ(r.telemetry.state.dropped() - dropped_before, 40u);
  EXPECT_EQ(r.telemetry.state.backlog(), 0u);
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
  EXPECT_DOUBLE_EQ(g.imu_age_s, 1e-3);  // fed one period before the cycle
  EXPECT_DOUBLE_EQ(g.rate_hz, 1000.0);
  EXPECT_EQ(g.encoder_failures, 0u);
  EXPECT_GT(g.can_rx_frames, 0u);
}

// Each driver's health in Diagnostics: how old its fault-code answer, temperatures and battery
// reading are (-1: none yet), and the battery as each one reads it.
TEST(ControlLoop, DiagnosticsCarryEachDriversHealthAndItsAge) {
  InMemoryLoop r(true);
  r.answers = false;
  for (int i = 0; i < 100; ++i) {
    r.feed(true, {11.5, std::nan("")});
    r.cycle();
  }
  DiagnosticsSample g;
  ASSERT_TRUE(r.telemetry.diagnostics.pop(g));
  EXPECT_EQ(g.left_fault_age_s, -1.0);
  EXPECT_EQ(g.right_fault_age_s, -1.0);
  EXPECT_DOUBLE_EQ(g.left_temp_age_s, 1e-3);
  EXPECT_DOUBLE_EQ(g.right_temp_age_s, 1e-3);
  EXPECT_DOUBLE_EQ(g.left_battery_v, 11.5);
  EXPECT_DOUBLE_EQ(g.left_battery_age_s, 1e-3);
  EXPECT_EQ(g.right_battery_age_s, -1.0);
  r.answers = true;
  for (int i = 0; i < 100; ++i) {
    r.feed(i < 30);  // the IMU silent for the last 70 cycles: the drivers' ages stay fresh
    r.cycle();
  }
  ASSERT_TRUE(r.telemetry.diagnostics.pop(g));
  EXPECT_DOUBLE_EQ(g.left_fault_age_s, 1e-3);
  EXPECT_DOUBLE_EQ(g.right_fault_age_s, 1e-3);
  EXPECT_DOUBLE_EQ(g.right_battery_v, 12.0);
  EXPECT_DOUBLE_EQ(g.right_battery_age_s, 1e-3);
  EXPECT_DOUBLE_EQ(g.imu_age_s, 71e-3);
}

TEST(ControlLoop, CommandsSwitchTheControllerLiveAndEstopLatchesUntilArmed) {
  InMemoryLoop r(true);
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
  (void)r.sent();
  int nonzero = 0;
  for (int i = 0; i < 100; ++i) {
    r.feed(true);
    r.counts = static_cast<std::uint16_t>(3000 + i);
    r.cycle();
    nonzero += r.sent().nonzero;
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
TEST(ControlLoop, ASelectedControllerHoldsTheRobotWhereItIs) {
  InMemoryLoop r(true);
  r.warm_up();
  ASSERT_EQ(r.loop->state(), LoopState::kBalancing);
  r.feed(true);
  r.cycle();  // the first balancing step: the wheel's origin is set here
  const double start = r.loop->estimate().wheel_rad;
  // The robot rolls upright by 3 motor turns (1.05 rad of wheel at 18:1) along a smooth
  // (half-cosine) profile over 1 s, so that the estimator is hardly shaken, then stands.
  const std::uint32_t from = r.counts;
  for (int i = 1; i <= 1300; ++i) {
    const double x = std::min(i, 1000) / 1000.0;
    const auto counts = static_cast<std::uint32_t>(
        from + std::lround(3 * 16384 * (1.0 - std::cos(std::numbers::pi * x)) / 2.0));
    r.counts = static_cast<std::uint16_t>(counts & 0x3FFF);
    r.feed(true);
    r.cycle();
  }
  ASSERT_GT(std::abs(r.loop->estimate().wheel_rad - start), 1.0);
  ASSERT_TRUE(r.telemetry.commands.push({CommandKind::kSelectController, ControllerKind::kLqr}));
  const GainRow K = lqr_design(r.c.robot, r.c.control).K;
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

// balancerd --record whose writer cannot keep up: the ring is full, what the loop pushes is
// lost, and Diagnostics says how much (record_dropped), as the recorder counts it.
TEST(ControlLoop, EntriesTheRecorderLosesReachTheDiagnostics) {
  InMemoryLoop r(true);
  const auto recorder = std::make_unique<Recorder>();
  while (recorder->push({})) {
  }
  const std::uint64_t before = recorder->dropped();
  EXPECT_EQ(before, 1u) << "the push that found it full";
  r.loop->record_to(recorder.get());
  r.run(200);
  DiagnosticsSample g, last;
  while (r.telemetry.diagnostics.pop(g)) last = g;
  EXPECT_EQ(last.record_dropped, before + 200) << "one entry point a cycle (its bus unrecorded)";
  EXPECT_EQ(last.cycles, 200u);
}

}  // namespace
}  // namespace balancer
