// One 1 kHz cycle of estimation + control, per controller (target <= 1 us median); each codec of
// the devices' frames; balancerd's whole cycle (ControlLoop::cycle) on the in-memory bus; the gap
// identifier's update during its routine; and one physics step of each plant model.
// Run: build/bench/balancer_bench_cycle
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "balancer/config/config.hpp"
#include "balancer/control/control_input.hpp"
#include "balancer/control/controllers.hpp"
#include "balancer/control/gap_dither.hpp"
#include "balancer/drivers/as5047p.hpp"
#include "balancer/drivers/j1939_imu.hpp"
#include "balancer/drivers/vesc_protocol.hpp"
#include "balancer/estimation/gap_identifier.hpp"
#include "balancer/sim/robot_model.hpp"
#include "still_robot.hpp"

namespace {

const balancer::Config& paper() {
  static const balancer::Config c = balancer::load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  return c;
}

void BM_EstimateAndControl(benchmark::State& st, balancer::ControllerKind kind) {
  const balancer::Config& c = paper();
  balancer::StateEstimator estimator(c.estimation);
  auto controller = balancer::make_controller(kind, c.robot, c.control);
  long k = 0;
  for (auto _ : st) {
    balancer::Measurements m;
    m.accel_x_mps2 = 0.2 * std::sin(0.01 * k);
    m.accel_z_mps2 = 9.8;
    m.gyro_rad_s = 0.1 * std::cos(0.01 * k);
    m.motor_angle_rad = 0.5 * std::sin(0.2 * k);  // reversals: backlash mode comes and goes
    benchmark::DoNotOptimize(controller->step(balancer::control_input(estimator.update(m, true))));
    ++k;
  }
}
BENCHMARK_CAPTURE(BM_EstimateAndControl, lqr, balancer::ControllerKind::kLqr);
BENCHMARK_CAPTURE(BM_EstimateAndControl, pid, balancer::ControllerKind::kPid);
BENCHMARK_CAPTURE(BM_EstimateAndControl, switching, balancer::ControllerKind::kSwitching);
BENCHMARK_CAPTURE(BM_EstimateAndControl, weighted, balancer::ControllerKind::kWeighted);
BENCHMARK_CAPTURE(BM_EstimateAndControl, load_lqr, balancer::ControllerKind::kLoadLqr);

// The codecs, each on a frame that changes every call (so that nothing is computed once).
void BM_DecodeImuAngularRate(benchmark::State& st) {
  can_frame f = balancer::j1939::encode_angular_rate(3, 0x80, {0.1, -0.2, 0.3});
  for (auto _ : st) {
    ++f.data[0];
    benchmark::DoNotOptimize(balancer::j1939::decode_angular_rate(f));
  }
}
BENCHMARK(BM_DecodeImuAngularRate);

void BM_DecodeImuAcceleration(benchmark::State& st) {
  can_frame f = balancer::j1939::encode_acceleration(2, 0x80, {0.1, 0.2, 9.81});
  for (auto _ : st) {
    ++f.data[0];
    benchmark::DoNotOptimize(balancer::j1939::decode_acceleration(f));
  }
}
BENCHMARK(BM_DecodeImuAcceleration);

void BM_DecodeVescStatus(benchmark::State& st, int which) {
  can_frame f = which == 1   ? balancer::vesc::encode_status1(1, {})
                : which == 4 ? balancer::vesc::encode_status4(1, {35.0, 30.0, 0.0, 0.0})
                             : balancer::vesc::encode_status5(1, {0, 12.0});
  for (auto _ : st) {
    ++f.data[1];
    if (which == 1) benchmark::DoNotOptimize(balancer::vesc::decode_status1(f));
    if (which == 4) benchmark::DoNotOptimize(balancer::vesc::decode_status4(f));
    if (which == 5) benchmark::DoNotOptimize(balancer::vesc::decode_status5(f));
  }
}
BENCHMARK_CAPTURE(BM_DecodeVescStatus, status1, 1);
BENCHMARK_CAPTURE(BM_DecodeVescStatus, status4, 4);
BENCHMARK_CAPTURE(BM_DecodeVescStatus, status5, 5);

void BM_DecodeVescFaultReply(benchmark::State& st) {
  std::array<can_frame, 8> replies;  // codes 0..7 in turn
  for (std::size_t i = 0; i < replies.size(); ++i)
    replies[i] = balancer::vesc::encode_fault_reply(1, 0xFE, static_cast<std::uint8_t>(i));
  std::size_t k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(
        balancer::vesc::decode_fault_reply(replies[k++ % replies.size()], 0xFE));
  }
}
BENCHMARK(BM_DecodeVescFaultReply);

void BM_EncodeVescFaultRequest(benchmark::State& st) {
  std::uint8_t id = 1;
  for (auto _ : st) {
    id = static_cast<std::uint8_t>(id % 2 + 1);
    benchmark::DoNotOptimize(balancer::vesc::request_fault_code(id, 0xFE));
  }
}
BENCHMARK(BM_EncodeVescFaultRequest);

void BM_EncodeVescDuty(benchmark::State& st) {
  double duty = 0.0;
  for (auto _ : st) {
    duty = duty > 0.9 ? -0.9 : duty + 1e-3;
    benchmark::DoNotOptimize(balancer::vesc::set_duty(1, duty));
  }
}
BENCHMARK(BM_EncodeVescDuty);

void BM_DecodeEncoderReply(benchmark::State& st) {
  std::uint16_t angle = 0;
  for (auto _ : st) {
    angle = static_cast<std::uint16_t>((angle + 7) & 0x3FFF);
    benchmark::DoNotOptimize(
        balancer::as5047p::decode(balancer::as5047p::data_reply(angle, false)));
  }
  st.SetLabel("with the reply's parity made");
}
BENCHMARK(BM_DecodeEncoderReply);

// balancerd's whole cycle, as the RT thread runs it, on the in-memory bus: the frames of a robot
// standing still delivered, ControlLoop::cycle (receive and decode, the encoder's two SPI frames
// through the AS5047P model, estimation, control, both commands sent, state sample and
// diagnostics into the telemetry ring), the ring drained.
void BM_WholeCycle(benchmark::State& st, balancer::ControllerKind kind) {
  using namespace balancer;
  Config c = paper();
  c.rt.estimator_warmup_s = 0.05;
  bench::StillRobotLoop robot(c, kind);
  std::int64_t now = 1'000'000'000;
  const auto one = [&] {
    now += 1'000'000;
    robot.cycle(now);
    for (StateSample s; robot.telemetry().state.pop(s);) benchmark::DoNotOptimize(s);
    for (DiagnosticsSample d; robot.telemetry().diagnostics.pop(d);) benchmark::DoNotOptimize(d);
    for (LogRecord r; robot.log().pop(r);) benchmark::DoNotOptimize(r);
  };
  while (robot.loop().state() != LoopState::kBalancing && now < 10'000'000'000) one();
  if (robot.loop().state() != LoopState::kBalancing) {
    st.SkipWithError("the loop did not reach balancing");
  }
  for (auto _ : st) one();
  st.SetLabel(std::string(to_string(robot.loop().state())) + ", " +
              std::to_string(robot.frames_per_cycle()) + " frames in, 2 commands out");
}
BENCHMARK_CAPTURE(BM_WholeCycle, lqr, balancer::ControllerKind::kLqr);
BENCHMARK_CAPTURE(BM_WholeCycle, load_lqr, balancer::ControllerKind::kLoadLqr);

// The identifier fed a rattle (its busiest case: a rebound every 15-30 ms, each measured by a
// bisection) under the routine's dither. Every 250th update analyses the last 1000 samples; the
// counter max_us is the slowest single update seen, that analysis.
void BM_GapIdentifierUpdate(benchmark::State& st) {
  const balancer::GapIdentifierParams p = balancer::gap_identifier_params(paper());
  balancer::GapIdentifier id(p);
  const balancer::GapDither d;
  const double w = p.contact_frequency_rad_s, v = 20.0, gap = 0.366;
  const double flight = gap / v, arc = std::numbers::pi / w, period = 2.0 * (flight + arc);
  long k = 0;
  double slowest_s = 0.0;
  for (auto _ : st) {
    const double t = static_cast<double>(k % 10000) * 1e-3;
    double u = std::fmod(t, period);
    const double delta = u < flight            ? -0.5 * gap + v * u
                         : (u -= flight) < arc ? 0.5 * gap + v / w * std::sin(w * u)
                         : (u -= arc) < flight ? 0.5 * gap - v * u
                                               : -0.5 * gap - v / w * std::sin(w * (u - flight));
    const auto start = std::chrono::steady_clock::now();
    id.update({delta + 2.0 * t, 0.01, 0.0, 0.01, 0.1, balancer::gap_dither_V(d, t)});
    slowest_s = std::max(
        slowest_s, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    if (++k % 10000 == 0) id.reset();  // a new routine every 10 s of samples
  }
  st.counters["max_us"] = slowest_s * 1e6;
}
BENCHMARK(BM_GapIdentifierUpdate);

void BM_PhysicsStep(benchmark::State& st, balancer::BacklashModelKind kind) {
  const balancer::RobotModel m(paper().robot, kind);
  balancer::RobotState s = m.rest_state(0.01);
  long k = 0;
  for (auto _ : st) {
    m.step(s, {(k / 200) % 2 ? 6.0 : -6.0, 0.0}, 5e-5);
    benchmark::DoNotOptimize(s);
    ++k;
    if (k % 20000 == 0) s = m.rest_state(0.01);  // keep it near upright
  }
}
BENCHMARK_CAPTURE(BM_PhysicsStep, none, balancer::BacklashModelKind::kNone);
BENCHMARK_CAPTURE(BM_PhysicsStep, hysteresis, balancer::BacklashModelKind::kHysteresis);
BENCHMARK_CAPTURE(BM_PhysicsStep, sandwich, balancer::BacklashModelKind::kSandwich);

}  // namespace

BENCHMARK_MAIN();
