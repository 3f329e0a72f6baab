// The devices' health in balancerd's cycle on the in-memory bus (in_memory_loop.hpp): each
// driver's battery reading and fault code, what is ignored and counted, bus-off and the CAN link
// down or bouncing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "balancer/drivers/can_bus.hpp"
#include "balancer/drivers/in_memory_can_bus.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "in_memory_loop.hpp"

namespace balancer {
namespace {

using test::InMemoryLoop;
using test::kMs;
using test::Sent;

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

}  // namespace
}  // namespace balancer
